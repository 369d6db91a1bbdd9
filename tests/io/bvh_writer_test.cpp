// The writer: exact text layout, round trips, precision, atomic writes and
// refusal of in-memory data that no reader could load back.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "bvh_test_util.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/io/bvh.h"
#include "support/test_paths.h"

using namespace funphase;
using namespace funphase::io;
using funphase::testing::expect_same_bvh;
using funphase::testing::kThreeJointBvh;

namespace {
Bvh one_joint(std::vector<double> values) {
  Bvh bvh;
  BvhJoint root;
  root.name = "Root";
  root.channels = {Channel::Xposition};
  bvh.joints.push_back(root);
  bvh.num_frames = static_cast<int64_t>(values.size());
  bvh.values = std::move(values);
  return bvh;
}
}  // namespace

TEST(BvhWriter, ThreeJointFileHasTheStandardLayout) {
  const std::string expected =
      "HIERARCHY\n"
      "ROOT Hips\n"
      "{\n"
      "\tOFFSET 1.5 2 -3.25\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "\tJOINT Spine\n"
      "\t{\n"
      "\t\tOFFSET 0 10 0\n"
      "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
      "\t\tJOINT Head\n"
      "\t\t{\n"
      "\t\t\tOFFSET 0 5.5 0.25\n"
      "\t\t\tCHANNELS 3 Yrotation Xrotation Zrotation\n"
      "\t\t\tEnd Site\n"
      "\t\t\t{\n"
      "\t\t\t\tOFFSET 0 3 0\n"
      "\t\t\t}\n"
      "\t\t}\n"
      "\t}\n"
      "}\n"
      "MOTION\n"
      "Frames: 2\n"
      "Frame Time: 0.0333333\n"
      "1 2 3 4 5 6 7 8 9 10 11 12\n"
      "-1 -2 -3 -4 -5 -6 -7 -8 -9 -10 -11 -12.5\n";
  EXPECT_EQ(format_bvh(parse_bvh(kThreeJointBvh, "three.bvh")), expected);
}

TEST(BvhWriter, RoundTripKeepsSeveralRootsEndSitesAndChannelOrders) {
  const std::string text =
      "HIERARCHY\nROOT A\n{\n OFFSET 1 2 3\n CHANNELS 0\n JOINT B\n {\n  OFFSET 0 1 0\n  CHANNELS 2 Yrotation Xrotation\n"
      "  End Site\n  {\n   OFFSET 0 1 0\n  }\n  End Site\n  {\n   OFFSET 1 0 0\n  }\n }\n}\n"
      "ROOT Left Arm\n{\n OFFSET 0 0 0\n CHANNELS 4 Zposition Xrotation Zrotation Yrotation\n}\n"
      "MOTION\nFrames: 2\nFrame Time: 0.008333333333333333\n10 20 1 2 3 4\n11 21 2 3 4 5\n";
  Bvh original = parse_bvh(text, "multi.bvh");
  Bvh again = parse_bvh(format_bvh(original), "formatted.bvh");
  expect_same_bvh(original, again, 0.0);
  EXPECT_EQ(again.frame_time, 1.0 / 120.0);
}

TEST(BvhWriter, ValuesKeepEnoughPrecision) {
  const std::vector<double> values = {452.225123,  452.2251234567, -0.0001234, 1e-4,   1.0 / 3.0, 0.1 + 0.2,
                                      123456.789012, -98765.4321987, 1e-9,     -0.0,   1e12 / 7.0, 5e-5};
  Bvh bvh = one_joint(values);
  Bvh again = parse_bvh(format_bvh(bvh), "precision.bvh");
  ASSERT_EQ(again.values.size(), values.size());
  for (size_t i = 0; i < values.size(); ++i) EXPECT_NEAR(again.values[i], values[i], 5e-7) << i;
  // Values with at most 6 decimals come back bit-exact.
  EXPECT_EQ(again.values[0], 452.225123);
  EXPECT_EQ(again.values[3], 1e-4);
  EXPECT_EQ(again.values[6], 123456.789012);
}

TEST(BvhWriter, NumbersAreCompact) {
  const std::string text = format_bvh(one_joint({1.0 / 3.0, 2.5, -0.0, 1e-9, 100}));
  const std::string motion = text.substr(text.find("Frame Time:"));
  EXPECT_EQ(motion, "Frame Time: 0.03333333333333333\n0.333333\n2.5\n0\n0\n100\n");
}

TEST(BvhWriter, WriteBvhIsReadableAndReplacesAtomically) {
  auto dir = funphase::testing::temp_dir("bvh_writer");
  auto path = dir / "sub" / "three.bvh";
  Bvh bvh = parse_bvh(kThreeJointBvh, "three.bvh");
  write_text_atomically(path, "old");
  write_bvh(path, bvh);
  expect_same_bvh(bvh, read_bvh(path), 0.0);
  EXPECT_EQ(read_file(path), format_bvh(bvh));
  std::filesystem::remove_all(dir);
}

TEST(BvhWriter, RejectsJointsOutOfDepthFirstOrder) {
  // R { A }, S: fine as read. Re-parenting to R { S }, A would write S before
  // A while the value columns say A comes first.
  Bvh bvh = parse_bvh(
      "HIERARCHY\nROOT R\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\nJOINT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Yrotation\n}\n}\n"
      "ROOT S\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n}\nMOTION\nFrames: 1\nFrame Time: 1\n1 2 3\n",
      "order.bvh");
  EXPECT_NO_THROW(format_bvh(bvh));
  bvh.joints[1].parent = -1;
  bvh.joints[2].parent = 0;
  try {
    format_bvh(bvh);
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not in depth-first order (joint 'S' is at index 2"), std::string::npos)
        << e.what();
  }
}

TEST(BvhWriter, RejectsInconsistentData) {
  Bvh good = parse_bvh(kThreeJointBvh, "three.bvh");
  auto expect_rejected = [](const Bvh& bvh, const std::string& fragment) {
    try {
      format_bvh(bvh);
      ADD_FAILURE() << "expected Error with " << fragment;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  Bvh short_values = good;
  short_values.values.pop_back();
  expect_rejected(short_values, "values has 23 entries, expected 2 frames x 12 channels");
  Bvh nan_value = good;
  nan_value.values[5] = std::numeric_limits<double>::quiet_NaN();
  expect_rejected(nan_value, "value 5 is not finite");
  Bvh zero_time = good;
  zero_time.frame_time = 0;
  expect_rejected(zero_time, "frame_time must be positive");
  Bvh duplicate = good;
  duplicate.joints[2].name = "Spine";
  expect_rejected(duplicate, "duplicate joint name 'Spine'");
  Bvh bad_name = good;
  bad_name.joints[1].name = "Sp\nine";
  expect_rejected(bad_name, "unwritable name");
  Bvh bad_parent = good;
  bad_parent.joints[1].parent = 2;
  expect_rejected(bad_parent, "not an earlier joint");
  Bvh no_frames = good;
  no_frames.num_frames = 0;
  no_frames.values.clear();
  expect_rejected(no_frames, "num_frames must be at least 1");
}
