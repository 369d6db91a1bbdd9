// Valid BVH input parses to exactly the expected structure and values.
#include <gtest/gtest.h>

#include "bvh_test_util.h"
#include "funphase/core/error.h"
#include "funphase/io/bvh.h"

using namespace funphase;
using namespace funphase::io;
using funphase::testing::expect_same_bvh;
using funphase::testing::kThreeJointBvh;
using funphase::testing::three_joint_hierarchy;

namespace {
std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size())) {
    text.replace(at, from.size(), to);
  }
  return text;
}
}  // namespace

TEST(BvhReader, ThreeJointFileHasExactStructureAndValues) {
  Bvh bvh = parse_bvh(kThreeJointBvh, "three.bvh");
  ASSERT_EQ(bvh.joints.size(), 3u);
  EXPECT_EQ(bvh.joints[0].name, "Hips");
  EXPECT_EQ(bvh.joints[1].name, "Spine");
  EXPECT_EQ(bvh.joints[2].name, "Head");
  EXPECT_EQ(bvh.joints[0].parent, -1);
  EXPECT_EQ(bvh.joints[1].parent, 0);
  EXPECT_EQ(bvh.joints[2].parent, 1);
  EXPECT_EQ(bvh.joints[0].offset, (motion::Vec3{1.5, 2.0, -3.25}));
  EXPECT_EQ(bvh.joints[1].offset, (motion::Vec3{0, 10, 0}));
  EXPECT_EQ(bvh.joints[2].offset, (motion::Vec3{0, 5.5, 0.25}));
  EXPECT_EQ(bvh.joints[0].channels,
            (std::vector<Channel>{Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Zrotation,
                                  Channel::Xrotation, Channel::Yrotation}));
  EXPECT_EQ(bvh.joints[1].channels, (std::vector<Channel>{Channel::Zrotation, Channel::Xrotation, Channel::Yrotation}));
  EXPECT_EQ(bvh.joints[2].channels, (std::vector<Channel>{Channel::Yrotation, Channel::Xrotation, Channel::Zrotation}));
  EXPECT_TRUE(bvh.joints[0].end_sites.empty());
  EXPECT_TRUE(bvh.joints[1].end_sites.empty());
  ASSERT_EQ(bvh.joints[2].end_sites.size(), 1u);
  EXPECT_EQ(bvh.joints[2].end_sites[0], (motion::Vec3{0, 3, 0}));
  EXPECT_EQ(bvh.num_frames, 2);
  EXPECT_DOUBLE_EQ(bvh.frame_time, 0.0333333);
  EXPECT_EQ(bvh.num_channels(), 12);
  EXPECT_EQ(bvh.channel_offset(0), 0);
  EXPECT_EQ(bvh.channel_offset(1), 6);
  EXPECT_EQ(bvh.channel_offset(2), 9);
  ASSERT_EQ(bvh.values.size(), 24u);
  for (int c = 0; c < 12; ++c) EXPECT_EQ(bvh.value(0, c), c + 1);
  for (int c = 0; c < 11; ++c) EXPECT_EQ(bvh.value(1, c), -(c + 1));
  EXPECT_EQ(bvh.value(1, 11), -12.5);
}

TEST(BvhReader, SkeletonCarriesNamesParentsOffsetsOrdersAndEndSites) {
  motion::Skeleton s = parse_bvh(kThreeJointBvh, "three.bvh").skeleton();
  EXPECT_EQ(s.names, (std::vector<std::string>{"Hips", "Spine", "Head"}));
  EXPECT_EQ(s.parents, (std::vector<int64_t>{-1, 0, 1}));
  EXPECT_EQ(s.offsets[2], (motion::Vec3{0, 5.5, 0.25}));
  EXPECT_EQ(s.euler_orders, (std::vector<std::string>{"ZXY", "ZXY", "YXZ"}));
  ASSERT_EQ(s.end_sites.size(), 3u);
  EXPECT_TRUE(s.end_sites[0].empty());
  ASSERT_EQ(s.end_sites[2].size(), 1u);
  EXPECT_EQ(s.end_sites[2][0], (motion::Vec3{0, 3, 0}));
}

TEST(BvhReader, CrlfParsesIdentically) {
  Bvh lf = parse_bvh(kThreeJointBvh, "lf.bvh");
  Bvh crlf = parse_bvh(replace_all(kThreeJointBvh, "\n", "\r\n"), "crlf.bvh");
  expect_same_bvh(lf, crlf, 0.0);
}

TEST(BvhReader, TrailingWhitespaceAndSpacesForTabsParseIdentically) {
  Bvh plain = parse_bvh(kThreeJointBvh, "plain.bvh");
  std::string padded = replace_all(replace_all(kThreeJointBvh, "\n", " \t \n"), "\t", "    ");
  expect_same_bvh(plain, parse_bvh(padded, "padded.bvh"), 0.0);
  expect_same_bvh(plain, parse_bvh("\xEF\xBB\xBF" + kThreeJointBvh + "\n\n  \n", "bom.bvh"), 0.0);
}

TEST(BvhReader, ErrorLinesCountCrlfLinesOnce) {
  std::string crlf = replace_all(kThreeJointBvh, "\n", "\r\n");
  crlf = replace_all(crlf, "CHANNELS 3 Yrotation", "CHANNELS 3 Wrotation");
  try {
    parse_bvh(crlf, "crlf.bvh");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 13);
  }
}

TEST(BvhReader, ValuesMayWrapAcrossLines) {
  std::string wrapped = three_joint_hierarchy() +
                        "Frames: 2\nFrame Time: 0.0333333\n1 2 3 4 5\n6 7 8 9 10 11 12 -1\n-2 -3 -4 -5 -6 -7 -8 -9 -10\n"
                        "-11 -12.5\n";
  expect_same_bvh(parse_bvh(kThreeJointBvh, "a.bvh"), parse_bvh(wrapped, "wrapped.bvh"), 0.0);
}

TEST(BvhReader, SixChannelsOnEveryJoint) {
  // The Bandai Namco layout: every joint carries translations too.
  const std::string text =
      "HIERARCHY\nROOT joint_Root\n{\n\tOFFSET 0.0 0.0 0.0\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation \n"
      "\tJOINT Hips\n\t{\n\t\tOFFSET -0.726466 93.3139 -2.00062\n"
      "\t\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation \n"
      "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0.0 0.0 0.0\n\t\t}\n\t}\n}\n"
      "MOTION\nFrames:\t2\nFrame Time:\t0.0333333\n"
      "0 0 0 0 0 -0 -0.158208 91.2775 -427.272 82.6264 -0.469835 -17.7826\n"
      "0 0 0 0 0 0 -0.1 91.3 -426 82 -0.4 -17\n";
  Bvh bvh = parse_bvh(text, "namco.bvh");
  ASSERT_EQ(bvh.joints.size(), 2u);
  for (const BvhJoint& joint : bvh.joints) {
    EXPECT_EQ(joint.channels,
              (std::vector<Channel>{Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Zrotation,
                                    Channel::Xrotation, Channel::Yrotation}));
  }
  EXPECT_EQ(bvh.channel_offset(1), 6);
  EXPECT_EQ(bvh.value(0, 6), -0.158208);
  EXPECT_EQ(bvh.value(0, 8), -427.272);
  EXPECT_EQ(bvh.value(1, 11), -17);
  EXPECT_EQ(bvh.joints[1].offset, (motion::Vec3{-0.726466, 93.3139, -2.00062}));
  EXPECT_EQ(bvh.skeleton().euler_orders, (std::vector<std::string>{"ZXY", "ZXY"}));
}

TEST(BvhReader, SeveralRootsZeroChannelJointsAndPartialRotations) {
  const std::string text =
      "HIERARCHY\n"
      "ROOT A\n{\n OFFSET 1 2 3\n CHANNELS 0\n JOINT B\n {\n  OFFSET 0 1 0\n  CHANNELS 2 yrotation XROTATION\n"
      "  End Site\n  {\n   OFFSET 0 1 0\n  }\n  End Site\n  {\n   OFFSET 1 0 0\n  }\n }\n}\n"
      "ROOT Left Arm {\n OFFSET 0 0 0\n CHANNELS 1 Zposition\n JOINT C\n {\n  OFFSET 0 0 1\n }\n}\n"
      "MOTION\nFrames:3\nFrame Time: 0.5\n10 20 1\n11 21 2\n12 22 +3\n";
  Bvh bvh = parse_bvh(text, "multi.bvh");
  ASSERT_EQ(bvh.joints.size(), 4u);
  EXPECT_EQ(bvh.joints[2].name, "Left Arm");
  EXPECT_EQ(bvh.joints[2].parent, -1);
  EXPECT_EQ(bvh.joints[3].parent, 2);
  EXPECT_TRUE(bvh.joints[0].channels.empty());
  EXPECT_TRUE(bvh.joints[3].channels.empty());
  EXPECT_EQ(bvh.joints[1].channels, (std::vector<Channel>{Channel::Yrotation, Channel::Xrotation}));
  ASSERT_EQ(bvh.joints[1].end_sites.size(), 2u);
  EXPECT_EQ(bvh.joints[1].end_sites[1], (motion::Vec3{1, 0, 0}));
  EXPECT_EQ(bvh.num_channels(), 3);
  EXPECT_EQ(bvh.channel_offset(2), 2);
  EXPECT_EQ(bvh.value(2, 2), 3);
  EXPECT_EQ(bvh.frame_time, 0.5);
  EXPECT_EQ(bvh.skeleton().euler_orders, (std::vector<std::string>{"ZXY", "YXZ", "ZXY", "ZXY"}));
}

TEST(BvhReader, DeepHierarchy) {
  // 3000 nested joints: the parser must not recurse per level.
  const int depth = 3000;
  std::string text = "HIERARCHY\n";
  for (int j = 0; j < depth; ++j) {
    text += (j == 0 ? "ROOT j" : "JOINT j") + std::to_string(j) + "\n{\nOFFSET 0 1 0\nCHANNELS 1 Xrotation\n";
  }
  for (int j = 0; j < depth; ++j) text += "}\n";
  text += "MOTION\nFrames: 1\nFrame Time: 1\n";
  for (int j = 0; j < depth; ++j) text += std::to_string(j) + " ";
  BvhLimits limits;
  limits.max_joints = depth;  // above the default cap of real motion capture
  Bvh bvh = parse_bvh(text, "deep.bvh", limits);
  ASSERT_EQ(bvh.joints.size(), static_cast<size_t>(depth));
  EXPECT_EQ(bvh.joints[depth - 1].parent, depth - 2);
  EXPECT_EQ(bvh.value(0, depth - 1), depth - 1);
}

TEST(BvhChannel, NamesAndKinds) {
  EXPECT_STREQ(channel_name(Channel::Xposition), "Xposition");
  EXPECT_STREQ(channel_name(Channel::Zrotation), "Zrotation");
  EXPECT_FALSE(is_rotation(Channel::Yposition));
  EXPECT_TRUE(is_rotation(Channel::Yrotation));
}
