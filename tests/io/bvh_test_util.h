// Small inline BVH texts and comparisons shared by the io tests.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "funphase/io/bvh.h"

namespace funphase::testing {

// Three joints, 6 + 3 + 3 channels, one End Site, 2 frames.
inline const std::string kThreeJointBvh =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "\tOFFSET 1.5 2.0 -3.25\n"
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

// The hierarchy of kThreeJointBvh up to and including "MOTION\n".
inline std::string three_joint_hierarchy() {
  return kThreeJointBvh.substr(0, kThreeJointBvh.find("MOTION\n") + 7);
}

// 1-based line of the first occurrence of `needle` in `text`.
inline int64_t line_of(const std::string& text, const std::string& needle) {
  size_t at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << "test text lacks " << needle;
  int64_t line = 1;
  for (size_t i = 0; i < at && i < text.size(); ++i) line += text[i] == '\n';
  return line;
}

inline void expect_same_bvh(const io::Bvh& a, const io::Bvh& b, double tolerance) {
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (size_t j = 0; j < a.joints.size(); ++j) {
    const io::BvhJoint& x = a.joints[j];
    const io::BvhJoint& y = b.joints[j];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.parent, y.parent) << x.name;
    EXPECT_EQ(x.channels, y.channels) << x.name;
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(x.offset[i], y.offset[i], tolerance) << x.name;
    ASSERT_EQ(x.end_sites.size(), y.end_sites.size()) << x.name;
    for (size_t s = 0; s < x.end_sites.size(); ++s) {
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(x.end_sites[s][i], y.end_sites[s][i], tolerance) << x.name;
    }
  }
  EXPECT_EQ(a.frame_time, b.frame_time);
  EXPECT_EQ(a.num_frames, b.num_frames);
  ASSERT_EQ(a.values.size(), b.values.size());
  size_t bad = 0;
  for (size_t i = 0; i < a.values.size(); ++i) {
    if (!(std::fabs(a.values[i] - b.values[i]) <= tolerance) && bad++ < 5) {
      ADD_FAILURE() << "value " << i << ": " << a.values[i] << " vs " << b.values[i];
    }
  }
  EXPECT_EQ(bad, 0u);
}

}  // namespace funphase::testing
