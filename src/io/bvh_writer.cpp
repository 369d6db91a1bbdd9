// BVH writer. OFFSETs, End Sites and the Frame Time are written as the
// shortest text that reads back to the exact same double (std::to_chars).
// Channel values are written as the shorter of two forms: that one, or fixed
// point with 6 decimals and trailing zeros cut (error <= 5e-7). Values that
// came from a BVH file with <= 6 decimals therefore come back bit-exact, and
// computed values cost at most ~11 bytes instead of 17-digit noise.
#include <charconv>
#include <cmath>
#include <unordered_set>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/io/bvh.h"

namespace funphase::io {
namespace {

void append_number(std::string& out, double v) {
  if (v == 0) {  // also turns -0 into 0
    out += '0';
    return;
  }
  char shortest[32];
  const char* shortest_end = std::to_chars(shortest, shortest + sizeof shortest, v).ptr;
  const size_t shortest_size = static_cast<size_t>(shortest_end - shortest);
  // Plain notation with <= 6 decimals is already what the fixed form would
  // give: skip computing it (the usual case for values read from files).
  const char* dot = nullptr;
  bool exponent = false;
  for (const char* c = shortest; c < shortest_end; ++c) {
    if (*c == '.') dot = c;
    if (*c == 'e') exponent = true;
  }
  if (!exponent && (dot == nullptr || shortest_end - dot - 1 <= 6)) {
    out.append(shortest, shortest_size);
    return;
  }
  if (std::fabs(v) < 1e9) {
    char fixed[48];
    char* last = std::to_chars(fixed, fixed + sizeof fixed, v, std::chars_format::fixed, 6).ptr;
    while (last[-1] == '0') --last;
    if (last[-1] == '.') --last;
    size_t fixed_size = static_cast<size_t>(last - fixed);
    if (fixed_size == 2 && fixed[0] == '-' && fixed[1] == '0') {
      out += '0';
      return;
    }
    if (fixed_size < shortest_size) {
      out.append(fixed, fixed_size);
      return;
    }
  }
  out.append(shortest, shortest_size);
}

void append_exact(std::string& out, double v) {
  if (v == 0) {  // also turns -0 into 0
    out += '0';
    return;
  }
  char buffer[32];
  out.append(buffer, static_cast<size_t>(std::to_chars(buffer, buffer + sizeof buffer, v).ptr - buffer));
}

// OFFSETs and End Sites exactly: they define the skeleton, a file tool must
// keep them to the bit (`convert`), and a file holds few of them.
void append_vec3(std::string& out, const motion::Vec3& v) {
  for (int i = 0; i < 3; ++i) {
    out += ' ';
    append_exact(out, v[i]);
  }
}

[[noreturn]] void reject(const std::string& problem) { throw Error("format_bvh: " + problem); }

bool finite3(const motion::Vec3& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

// A name reads back identically only if it has no control bytes or braces
// and its spaces are single and inside (the reader joins tokens with one space).
bool name_reads_back(const std::string& name) {
  if (name.empty() || name.front() == ' ' || name.back() == ' ') return false;
  for (size_t i = 0; i < name.size(); ++i) {
    unsigned char c = static_cast<unsigned char>(name[i]);
    if (c < 0x20 || c == 0x7f || c == '{' || c == '}') return false;
    if (c == ' ' && name[i + 1] == ' ') return false;
  }
  return true;
}

// Everything the reader would refuse is refused here, so written files always load.
void check_writable(const Bvh& bvh) {
  if (bvh.joints.empty()) reject("no joints");
  std::unordered_set<std::string> names;
  for (size_t j = 0; j < bvh.joints.size(); ++j) {
    const BvhJoint& joint = bvh.joints[j];
    if (!name_reads_back(joint.name)) reject("joint " + std::to_string(j) + " has an unwritable name '" + joint.name + "'");
    if (!names.insert(joint.name).second) reject("duplicate joint name '" + joint.name + "'");
    if (joint.parent < -1 || joint.parent >= static_cast<int64_t>(j)) {
      reject("joint '" + joint.name + "' has parent " + std::to_string(joint.parent) + ", not an earlier joint");
    }
    if (joint.channels.size() > 6) reject("joint '" + joint.name + "' has more than 6 channels");
    for (size_t a = 0; a < joint.channels.size(); ++a) {
      for (size_t b = a + 1; b < joint.channels.size(); ++b) {
        if (joint.channels[a] == joint.channels[b]) reject("joint '" + joint.name + "' lists a channel twice");
      }
    }
    if (!finite3(joint.offset)) reject("joint '" + joint.name + "' has a non-finite OFFSET");
    for (const motion::Vec3& site : joint.end_sites) {
      if (!finite3(site)) reject("joint '" + joint.name + "' has a non-finite End Site OFFSET");
    }
  }
  if (!(bvh.frame_time > 0) || !std::isfinite(bvh.frame_time)) reject("frame_time must be positive and finite");
  if (bvh.num_frames < 1) reject("num_frames must be at least 1 (readers reject empty motion)");
  const int64_t expected = bvh.num_frames * bvh.num_channels();
  if (static_cast<int64_t>(bvh.values.size()) != expected) {
    reject("values has " + std::to_string(bvh.values.size()) + " entries, expected " +
           std::to_string(bvh.num_frames) + " frames x " + std::to_string(bvh.num_channels()) + " channels");
  }
  for (size_t i = 0; i < bvh.values.size(); ++i) {
    if (!std::isfinite(bvh.values[i])) reject("value " + std::to_string(i) + " is not finite");
  }
}

void append_hierarchy(std::string& out, const Bvh& bvh) {
  const int64_t count = static_cast<int64_t>(bvh.joints.size());
  std::vector<std::vector<int64_t>> children(bvh.joints.size());
  for (int64_t j = 0; j < count; ++j) {
    if (bvh.joints[j].parent >= 0) children[bvh.joints[j].parent].push_back(j);
  }
  out += "HIERARCHY\n";
  // Iterative pre-order walk; a negative entry -(j+1) closes joint j.
  std::vector<int64_t> stack;
  int64_t written = 0;
  for (int64_t root = count - 1; root >= 0; --root) {
    if (bvh.joints[root].parent < 0) stack.push_back(root);
  }
  int64_t depth = 0;
  auto indent = [&](int64_t d) { out.append(static_cast<size_t>(d), '\t'); };
  while (!stack.empty()) {
    int64_t entry = stack.back();
    stack.pop_back();
    if (entry < 0) {
      const BvhJoint& joint = bvh.joints[-entry - 1];
      for (const motion::Vec3& site : joint.end_sites) {
        indent(depth);
        out += "End Site\n";
        indent(depth);
        out += "{\n";
        indent(depth + 1);
        out += "OFFSET";
        append_vec3(out, site);
        out += '\n';
        indent(depth);
        out += "}\n";
      }
      --depth;
      indent(depth);
      out += "}\n";
      continue;
    }
    // Channel columns follow joint order, so the walk must visit joints in index order.
    if (entry != written) {
      reject("joints are not in depth-first order (joint '" + bvh.joints[entry].name + "' is at index " +
             std::to_string(entry) + " but would be written as joint " + std::to_string(written) + ")");
    }
    ++written;
    const BvhJoint& joint = bvh.joints[entry];
    indent(depth);
    out += joint.parent < 0 ? "ROOT " : "JOINT ";
    out += joint.name;
    out += '\n';
    indent(depth);
    out += "{\n";
    ++depth;
    indent(depth);
    out += "OFFSET";
    append_vec3(out, joint.offset);
    out += '\n';
    indent(depth);
    out += "CHANNELS ";
    out += std::to_string(joint.channels.size());
    for (Channel c : joint.channels) {
      out += ' ';
      out += channel_name(c);
    }
    out += '\n';
    stack.push_back(-entry - 1);
    const std::vector<int64_t>& kids = children[entry];
    for (auto it = kids.rbegin(); it != kids.rend(); ++it) stack.push_back(*it);
  }
}

}  // namespace

std::string format_bvh(const Bvh& bvh) {
  check_writable(bvh);
  std::string out;
  out.reserve(bvh.values.size() * 10 + bvh.joints.size() * 96 + 64);
  append_hierarchy(out, bvh);
  out += "MOTION\nFrames: ";
  out += std::to_string(bvh.num_frames);
  out += "\nFrame Time: ";
  append_exact(out, bvh.frame_time);
  out += '\n';
  // One frame per line: three.js and Blender read motion line by line.
  const size_t channels = static_cast<size_t>(bvh.num_channels());
  for (int64_t f = 0; f < bvh.num_frames; ++f) {
    const double* row = bvh.values.data() + static_cast<size_t>(f) * channels;
    for (size_t c = 0; c < channels; ++c) {
      if (c > 0) out += ' ';
      append_number(out, row[c]);
    }
    out += '\n';
  }
  return out;
}

void write_bvh(const std::filesystem::path& path, const Bvh& bvh) {
  write_text_atomically(path, format_bvh(bvh));
}

}  // namespace funphase::io
