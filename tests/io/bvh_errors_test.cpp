// Bad BVH input: every case is an InputError "<file>:<line>: <problem>" naming
// the right line, never a crash, a hang or garbage values. One test per case.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <random>

#include "bvh_test_util.h"
#include "funphase/core/error.h"
#include "funphase/io/bvh.h"

using namespace funphase;
using namespace funphase::io;
using funphase::testing::kThreeJointBvh;
using funphase::testing::line_of;
using funphase::testing::three_joint_hierarchy;

namespace {
const char* kSource = "bad.bvh";

// With FUNPHASE_FUZZ_CORPUS set to a folder, every malformed case below is
// also written there as a file (scripts/fuzz.sh seeds fuzz_bvh with them).
void keep_for_the_fuzzer(const std::string& text) {
  const char* dir = std::getenv("FUNPHASE_FUZZ_CORPUS");
  if (!dir) return;
  static int count = 0;
  const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string path = std::string(dir) + "/" + test->name() + "_" + std::to_string(count++) + ".bvh";
  std::ofstream(path, std::ios::binary) << text;
}

// Parses `text`, expects an InputError at `line` whose problem contains `fragment`.
void expect_input_error(const std::string& text, int64_t line, const std::string& fragment,
                        const BvhLimits& limits = {}) {
  keep_for_the_fuzzer(text);
  try {
    Bvh bvh = parse_bvh(text, kSource, limits);
    ADD_FAILURE() << "expected an InputError containing '" << fragment << "', parsed " << bvh.joints.size()
                  << " joints";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), kSource);
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(e.problem().find(fragment), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()), std::string(kSource) + ":" + std::to_string(line) + ": " + e.problem());
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "message must be one line";
  }
}

std::string with_replaced(std::string text, const std::string& from, const std::string& to) {
  size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

std::string with_motion(const std::string& header_and_values) { return three_joint_hierarchy() + header_and_values; }
}  // namespace

TEST(BvhErrors, EmptyFile) {
  expect_input_error("", 1, "empty file");
  expect_input_error(" \r\n\t\n", 1, "empty file");
}

TEST(BvhErrors, BinaryGarbage) {
  std::mt19937 rng(7);
  std::string bytes(512, '\0');
  for (char& b : bytes) b = static_cast<char>(rng() & 0xff);
  bytes[3] = '\0';
  try {
    parse_bvh(bytes, kSource);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(e.problem().find("binary content"), std::string::npos) << e.what();
  }
}

TEST(BvhErrors, BinaryControlBytesWithoutNul) {
  expect_input_error("HIERARCHY\nROOT Hi\x01ps\n", 2, "binary content: byte 0x01");
}

TEST(BvhErrors, NotBvhText) { expect_input_error("\n{\"json\": true}\n", 2, "not a BVH file: expected 'HIERARCHY'"); }

TEST(BvhErrors, MissingHierarchy) {
  expect_input_error(kThreeJointBvh.substr(kThreeJointBvh.find("ROOT")), 1, "missing HIERARCHY");
}

TEST(BvhErrors, TruncatedHierarchy) {
  std::string text = kThreeJointBvh.substr(0, kThreeJointBvh.find("\t\tJOINT Head"));
  expect_input_error(text, line_of(kThreeJointBvh, "\t\tJOINT Head"), "file ends inside joint 'Spine' opened at line 6");
}

TEST(BvhErrors, UnbalancedExtraClosingBrace) {
  std::string text = with_replaced(kThreeJointBvh, "}\nMOTION", "}\n}\nMOTION");
  expect_input_error(text, line_of(kThreeJointBvh, "MOTION"), "unbalanced braces: '}' without a matching '{'");
}

TEST(BvhErrors, UnbalancedMissingClosingBrace) {
  std::string text = with_replaced(kThreeJointBvh, "}\nMOTION", "MOTION");
  expect_input_error(text, line_of(text, "MOTION"), "'MOTION' inside joint 'Hips'");
}

TEST(BvhErrors, MissingMotion) {
  std::string text = kThreeJointBvh.substr(0, kThreeJointBvh.find("MOTION"));
  expect_input_error(text, line_of(kThreeJointBvh, "MOTION"), "missing MOTION section");
}

TEST(BvhErrors, MissingFramesCount) {
  std::string text = with_motion("Frames:\nFrame Time: 0.1\n1 2 3 4 5 6 7 8 9 10 11 12\n");
  expect_input_error(text, line_of(text, "Frames:"), "missing frame count");
}

TEST(BvhErrors, MissingFramesLabel) {
  std::string text = with_motion("Frame Time: 0.1\n1 2 3 4 5 6 7 8 9 10 11 12\n");
  expect_input_error(text, line_of(text, "Frame Time"), "expected 'Frames:' after MOTION, found 'Frame'");
}

TEST(BvhErrors, InvalidFramesCount) {
  std::string text = with_motion("Frames: 2.5\nFrame Time: 0.1\n");
  expect_input_error(text, line_of(text, "Frames:"), "frame count '2.5' is not a whole number");
}

TEST(BvhErrors, NegativeFrames) {
  std::string text = with_motion("Frames: -3\nFrame Time: 0.1\n");
  expect_input_error(text, line_of(text, "Frames:"), "frame count -3 is negative");
}

TEST(BvhErrors, AbsurdFramesOverLimit) {
  std::string text = with_motion("Frames: 99999999999999\nFrame Time: 0.1\n1 2 3\n");
  expect_input_error(text, line_of(text, "Frames:"), "exceeds the limit of 1000000 (limit max_frames)");
  std::string huge = with_motion("Frames: 99999999999999999999999\nFrame Time: 0.1\n1 2 3\n");
  expect_input_error(huge, line_of(huge, "Frames:"), "exceeds the limit");
}

TEST(BvhErrors, FramesTimesChannelsOverValueLimit) {
  BvhLimits limits;
  limits.max_values = 23;  // 2 frames x 12 channels = 24
  expect_input_error(kThreeJointBvh, line_of(kThreeJointBvh, "Frames:"), "2 frames x 12 channels exceeds the limit of 23",
                     limits);
}

TEST(BvhErrors, ChannelLessJointsCountAgainstTheJointFrameLimit) {
  // The case that escaped the values limit: thousands of joints without
  // channels and a huge frame count (a 250 KB file that asked for terabytes).
  std::string text = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Xposition Yposition Zposition\n";
  for (int j = 0; j < 1000; ++j) text += "\tJOINT J" + std::to_string(j) + "\n\t{\n\t\tOFFSET 0 1 0\n\t}\n";
  text += "}\nMOTION\nFrames: 100000\nFrame Time: 0.1\n0 0 0\n";
  expect_input_error(text, line_of(text, "Frames:"),
                     "100000 frames x 1001 joints exceeds the limit of 20000000 joint-frames (limit max_joint_frames)");
}

TEST(BvhErrors, FrameTimeOverLimit) {
  std::string text = with_motion("Frames: 1\nFrame Time: 1000\n1 2 3\n");
  expect_input_error(text, line_of(text, "Frame Time"), "Frame Time '1000' s exceeds the limit of 10.000000 s");
}

TEST(BvhErrors, DefaultLimitsCanBeRaised) {
  std::string text = with_motion("Frames: 1\nFrame Time: 1000\n1 2 3 4 5 6 7 8 9 10 11 12\n");
  const BvhLimits saved = default_bvh_limits();
  BvhLimits raised = saved;
  raised.max_frame_time = 2000;
  set_default_bvh_limits(raised);
  EXPECT_NO_THROW(parse_bvh(text, kSource));
  set_default_bvh_limits(saved);
  EXPECT_THROW(parse_bvh(text, kSource), InputError);
}

TEST(BvhErrors, ZeroFrames) {
  std::string text = with_motion("Frames: 0\nFrame Time: 0.1\n");
  expect_input_error(text, line_of(text, "Frames:"), "zero frames");
}

TEST(BvhErrors, FrameTimeZero) {
  std::string text = with_replaced(kThreeJointBvh, "Frame Time: 0.0333333", "Frame Time: 0");
  expect_input_error(text, line_of(text, "Frame Time"), "Frame Time must be a positive number of seconds, found '0'");
}

TEST(BvhErrors, FrameTimeNegative) {
  std::string text = with_replaced(kThreeJointBvh, "Frame Time: 0.0333333", "Frame Time: -0.01");
  expect_input_error(text, line_of(text, "Frame Time"), "must be a positive number of seconds, found '-0.01'");
}

TEST(BvhErrors, FrameTimeNonNumeric) {
  std::string text = with_replaced(kThreeJointBvh, "Frame Time: 0.0333333", "Frame Time: fast");
  expect_input_error(text, line_of(text, "Frame Time"), "Frame Time 'fast' is not a number");
}

TEST(BvhErrors, FrameTimeMissing) {
  std::string text = with_motion("Frames: 2\n1 2 3 4 5 6 7 8 9 10 11 12\n");
  expect_input_error(text, line_of(text, "1 2 3"), "expected 'Frame Time:' after the frame count, found '1'");
}

TEST(BvhErrors, TruncatedMotionNamesTheShortLine) {
  std::string text = with_motion("Frames: 2\nFrame Time: 0.1\n1 2 3 4 5 6 7 8 9 10 11 12\n-1 -2 -3 -4 -5\n");
  expect_input_error(text, line_of(text, "-1 -2"), "truncated motion: frame 2 of 2 has only 5 of 12 values");
}

TEST(BvhErrors, TruncatedMotionMissingWholeFrames) {
  std::string text = with_motion("Frames: 5\nFrame Time: 0.1\n1 2 3 4 5 6 7 8 9 10 11 12\n\n");
  expect_input_error(text, line_of(text, "1 2 3"), "the data ends after 1 of 5 frames (12 values each)");
}

TEST(BvhErrors, TrailingExtraValues) {
  std::string text = kThreeJointBvh + "13 14\n";
  expect_input_error(text, line_of(text, "13 14"), "extra value '13' after the last of 2 frames of 12 values");
}

TEST(BvhErrors, NonNumericValue) {
  std::string text = with_motion("Frames: 1\nFrame Time: 0.1\n1 2 3 4 5 6 7 8 9 ten 11 12\n");
  expect_input_error(text, line_of(text, "1 2 3"), "value 'ten' is not a number (frame 1, Head Yrotation)");
}

TEST(BvhErrors, ValueWithJunkSuffix) {
  std::string text = with_motion("Frames: 1\nFrame Time: 0.1\n1 2 3 4,5 5 6 7 8 9 10 11 12\n");
  expect_input_error(text, line_of(text, "1 2 3"), "value '4,5' is not a number (frame 1, Hips Zrotation)");
}

TEST(BvhErrors, NanValue) {
  std::string text = with_motion("Frames: 1\nFrame Time: 0.1\n1 2 3 4 5 6 7 8 9 10 11 nan\n");
  expect_input_error(text, line_of(text, "1 2 3"), "value 'nan' is not finite (frame 1, Head Zrotation)");
}

TEST(BvhErrors, InfValue) {
  std::string text = with_motion("Frames: 1\nFrame Time: 0.1\n-inf 2 3 4 5 6 7 8 9 10 11 12\n");
  expect_input_error(text, line_of(text, "-inf"), "value '-inf' is not finite (frame 1, Hips Xposition)");
}

TEST(BvhErrors, OverflowingValue) {
  std::string text = with_motion("Frames: 1\nFrame Time: 0.1\n1e999 2 3 4 5 6 7 8 9 10 11 12\n");
  expect_input_error(text, line_of(text, "1e999"), "value '1e999' is out of range");
}

TEST(BvhErrors, DuplicateJointNames) {
  std::string text = with_replaced(kThreeJointBvh, "JOINT Head", "JOINT Spine");
  expect_input_error(text, line_of(kThreeJointBvh, "JOINT Head"), "duplicate joint name 'Spine'");
}

TEST(BvhErrors, UnknownChannelName) {
  std::string text = with_replaced(kThreeJointBvh, "CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation");
  expect_input_error(text, line_of(text, "Wrotation"), "unknown channel name 'Wrotation' in joint 'Spine'");
}

TEST(BvhErrors, ChannelCountAboveListedNames) {
  std::string text = with_replaced(kThreeJointBvh, "CHANNELS 3 Zrotation", "CHANNELS 4 Zrotation");
  expect_input_error(text, line_of(text, "CHANNELS 4"), "CHANNELS of joint 'Spine' says 4 but lists 3 channel names");
}

TEST(BvhErrors, ChannelCountBelowListedNames) {
  std::string text = with_replaced(kThreeJointBvh, "CHANNELS 3 Zrotation", "CHANNELS 2 Zrotation");
  expect_input_error(text, line_of(text, "CHANNELS 2"), "says 2 but lists more channel names");
}

TEST(BvhErrors, ChannelListedTwice) {
  std::string text = with_replaced(kThreeJointBvh, "CHANNELS 3 Zrotation Xrotation", "CHANNELS 3 Zrotation Zrotation");
  expect_input_error(text, line_of(text, "Zrotation Zrotation"), "channel Zrotation listed twice in joint 'Spine'");
}

TEST(BvhErrors, AbsurdChannelCount) {
  std::string seven = with_replaced(kThreeJointBvh, "CHANNELS 3 Zrotation", "CHANNELS 7 Zrotation");
  expect_input_error(seven, line_of(seven, "CHANNELS 7"), "CHANNELS count 7 of joint 'Spine' is out of range 0..6");
  std::string huge = with_replaced(kThreeJointBvh, "CHANNELS 3 Zrotation", "CHANNELS 4000000000 Zrotation");
  expect_input_error(huge, line_of(huge, "CHANNELS 4000000000"), "out of range 0..6");
}

TEST(BvhErrors, ChannelCountNotANumber) {
  std::string text = with_replaced(kThreeJointBvh, "CHANNELS 3 Zrotation", "CHANNELS Zrotation");
  expect_input_error(text, line_of(text, "CHANNELS Zrotation"), "CHANNELS count 'Zrotation' of joint 'Spine' is not a whole number");
}

TEST(BvhErrors, OffsetWithTooFewNumbers) {
  std::string text = with_replaced(kThreeJointBvh, "OFFSET 0 10 0", "OFFSET 0 10");
  expect_input_error(text, line_of(text, "OFFSET 0 10"), "OFFSET of joint 'Spine' needs 3 numbers, found 2 before 'CHANNELS'");
}

TEST(BvhErrors, EndSiteOffsetWithTooFewNumbers) {
  std::string text = with_replaced(kThreeJointBvh, "OFFSET 0 3 0", "OFFSET 0");
  expect_input_error(text, line_of(text, "OFFSET 0\n"), "OFFSET of End Site of joint 'Head' needs 3 numbers, found 1 before '}'");
}

TEST(BvhErrors, OffsetWithTooManyNumbers) {
  std::string text = with_replaced(kThreeJointBvh, "OFFSET 0 10 0", "OFFSET 0 10 0 4");
  expect_input_error(text, line_of(text, "OFFSET 0 10 0 4"), "unexpected number '4' in joint 'Spine'");
}

TEST(BvhErrors, JointWithoutAName) {
  std::string text = with_replaced(kThreeJointBvh, "JOINT Head", "JOINT");
  expect_input_error(text, line_of(kThreeJointBvh, "JOINT Head"), "JOINT without a name");
}

TEST(BvhErrors, JointWithoutOffset) {
  std::string text = with_replaced(kThreeJointBvh, "\t\tOFFSET 0 10 0\n", "");
  expect_input_error(text, line_of(text, "\t}\n}"), "joint 'Spine' has no OFFSET");
}

TEST(BvhErrors, UnknownKeywordInJoint) {
  std::string text = with_replaced(kThreeJointBvh, "\t\tOFFSET 0 10 0\n", "\t\tOFFSET 0 10 0\n\t\tSCALE 2\n");
  expect_input_error(text, line_of(text, "SCALE"), "unexpected 'SCALE' in joint 'Spine'");
}

TEST(BvhErrors, TooManyJoints) {
  BvhLimits limits;
  limits.max_joints = 2;
  expect_input_error(kThreeJointBvh, line_of(kThreeJointBvh, "JOINT Head"), "more than 2 joints", limits);
}

TEST(BvhErrors, HierarchyWithoutRoot) {
  expect_input_error("HIERARCHY\nMOTION\nFrames: 1\nFrame Time: 1\n", 2, "HIERARCHY has no ROOT");
}

TEST(BvhErrors, ReadMissingFileNamesIt) {
  try {
    read_bvh("/nonexistent/funphase/walk.bvh");
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/funphase/walk.bvh"), std::string::npos) << e.what();
  }
}
