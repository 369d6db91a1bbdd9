// BVH reader: a recursive-descent parser over BvhLexer tokens for the
// hierarchy (iterative, so nesting depth is bounded only by max_joints), then
// a tight from_chars loop over the motion values, which are most of the bytes.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <unordered_set>

#include "bvh_lexer.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/io/bvh.h"

namespace funphase::io {
namespace {

using detail::BvhLexer;
using detail::quoted;
using detail::Token;

bool channel_from_name(std::string_view name, Channel& channel) {
  static constexpr Channel kAll[] = {Channel::Xposition, Channel::Yposition, Channel::Zposition,
                                     Channel::Xrotation, Channel::Yrotation, Channel::Zrotation};
  if (name.size() != 9) return false;
  for (Channel c : kAll) {
    const char* expected = channel_name(c);
    bool same = true;
    // Case-insensitive: some exporters write XROTATION or xrotation.
    for (size_t i = 0; i < 9 && same; ++i) same = (name[i] | 0x20) == (expected[i] | 0x20);
    if (same) {
      channel = c;
      return true;
    }
  }
  return false;
}

bool is_keyword(std::string_view t) {
  return t == "{" || t == "}" || t == "OFFSET" || t == "CHANNELS" || t == "JOINT" || t == "End" || t == "ROOT" ||
         t == "MOTION" || t == "HIERARCHY";
}

// One '{' block being read: a joint, or an End Site of `joint` (end_site).
struct OpenBlock {
  int64_t joint;
  bool end_site;
  int64_t line;  // where the block's keyword is
  bool has_offset = false;
  bool has_channels = false;
  bool has_children = false;
  motion::Vec3 end_offset{0, 0, 0};
};

class BvhParser {
 public:
  BvhParser(std::string_view text, const std::string& source, const BvhLimits& limits)
      : lex_(text, source), limits_(limits) {}

  Bvh parse() {
    Token first = lex_.next();
    if (first.at_end()) lex_.fail(1, "empty file");
    if (first.text != "HIERARCHY") {
      if (first.text == "ROOT") lex_.fail(first.line, "missing HIERARCHY keyword before ROOT");
      lex_.fail(first.line, "not a BVH file: expected 'HIERARCHY', found " + quoted(first.text));
    }
    parse_hierarchy();
    parse_motion_header();
    parse_values();
    return std::move(bvh_);
  }

 private:
  const std::string& joint_name(const OpenBlock& b) const { return bvh_.joints[b.joint].name; }
  std::string where(const OpenBlock& b) const {
    return (b.end_site ? "End Site of joint '" : "joint '") + joint_name(b) + "'";
  }

  void parse_hierarchy() {
    std::vector<OpenBlock> open;
    while (true) {
      Token t = lex_.next();
      if (open.empty()) {
        if (t.at_end()) {
          lex_.fail(lex_.line(), bvh_.joints.empty() ? "HIERARCHY has no ROOT"
                                                     : "missing MOTION section after the hierarchy");
        }
        if (t.text == "ROOT") {
          open_joint(t, -1, open);
        } else if (t.text == "MOTION") {
          if (bvh_.joints.empty()) lex_.fail(t.line, "HIERARCHY has no ROOT");
          return;
        } else if (t.text == "}") {
          lex_.fail(t.line, "unbalanced braces: '}' without a matching '{'");
        } else {
          lex_.fail(t.line, "expected ROOT or MOTION, found " + quoted(t.text));
        }
        continue;
      }
      OpenBlock& top = open.back();
      if (t.at_end()) {
        lex_.fail(lex_.line(), "file ends inside " + where(top) + " opened at line " + std::to_string(top.line) +
                                   " (missing '}')");
      }
      if (t.text == "OFFSET") {
        if (top.has_offset) lex_.fail(t.line, where(top) + " has a second OFFSET");
        if (top.has_children) lex_.fail(t.line, "OFFSET of " + where(top) + " must come before its children");
        motion::Vec3 offset = read_offset(t, top);
        if (top.end_site) {
          top.end_offset = offset;
        } else {
          bvh_.joints[top.joint].offset = offset;
        }
        top.has_offset = true;
      } else if (t.text == "}") {
        if (!top.has_offset) lex_.fail(t.line, where(top) + " has no OFFSET");
        if (top.end_site) bvh_.joints[top.joint].end_sites.push_back(top.end_offset);
        open.pop_back();
      } else if (top.end_site) {
        lex_.fail(t.line, "unexpected " + quoted(t.text) + " in " + where(top) + " (an End Site holds only OFFSET)");
      } else if (t.text == "CHANNELS") {
        if (top.has_channels) lex_.fail(t.line, where(top) + " has a second CHANNELS line");
        if (top.has_children) lex_.fail(t.line, "CHANNELS of " + where(top) + " must come before its children");
        read_channels(t, top);
        top.has_channels = true;
      } else if (t.text == "JOINT") {
        top.has_children = true;
        open_joint(t, top.joint, open);  // invalidates `top`
      } else if (t.text == "End") {
        Token site = lex_.next();
        if (site.text != "Site") lex_.fail(t.line, "expected 'End Site', found 'End' " + quoted(site.text));
        expect_open_brace("End Site");
        top.has_children = true;
        int64_t owner = top.joint;
        open.push_back(OpenBlock{owner, true, t.line});
      } else if (t.text == "MOTION" || t.text == "ROOT") {
        lex_.fail(t.line, "unbalanced braces: " + quoted(t.text) + " inside " + where(top) + " opened at line " +
                              std::to_string(top.line) + " (missing '}')");
      } else {
        double number;
        if (detail::parse_double(t.text, number)) {
          lex_.fail(t.line, "unexpected number " + quoted(t.text) + " in " + where(top) + " (OFFSET takes 3 numbers)");
        }
        lex_.fail(t.line, "unexpected " + quoted(t.text) + " in " + where(top));
      }
    }
  }

  void open_joint(const Token& keyword, int64_t parent, std::vector<OpenBlock>& open) {
    // A name may span several tokens ("Left Arm"); it ends at the line's end or at '{'.
    std::string name;
    while (!lex_.peek().at_end() && lex_.peek().line == keyword.line && lex_.peek().text != "{" &&
           lex_.peek().text != "}") {
      if (!name.empty()) name += ' ';
      name += lex_.next().text;
    }
    if (name.empty()) lex_.fail(keyword.line, std::string(keyword.text) + " without a name");
    if (!names_.insert(name).second) lex_.fail(keyword.line, "duplicate joint name '" + name + "'");
    if (static_cast<int64_t>(bvh_.joints.size()) >= limits_.max_joints) {
      lex_.fail(keyword.line, "more than " + std::to_string(limits_.max_joints) + " joints (limit max_joints)");
    }
    expect_open_brace(std::string(keyword.text) + " " + name);
    BvhJoint joint;
    joint.name = std::move(name);
    joint.parent = parent;
    bvh_.joints.push_back(std::move(joint));
    open.push_back(OpenBlock{static_cast<int64_t>(bvh_.joints.size()) - 1, false, keyword.line});
  }

  void expect_open_brace(const std::string& what) {
    Token brace = lex_.next();
    if (brace.text != "{") {
      lex_.fail(brace.at_end() ? lex_.line() : brace.line,
                "expected '{' after " + what + ", found " + (brace.at_end() ? "end of file" : quoted(brace.text)));
    }
  }

  motion::Vec3 read_offset(const Token& keyword, const OpenBlock& block) {
    motion::Vec3 offset;
    for (int i = 0; i < 3; ++i) {
      const Token& n = lex_.peek();
      if (!detail::parse_double(n.text, offset[i])) {
        lex_.fail(keyword.line, "OFFSET of " + where(block) + " needs 3 numbers, found " + std::to_string(i) +
                                    (n.at_end() ? " before end of file" : " before " + quoted(n.text)));
      }
      if (!std::isfinite(offset[i])) lex_.fail(n.line, "OFFSET of " + where(block) + " is not finite: " + quoted(n.text));
      lex_.next();
    }
    return offset;
  }

  void read_channels(const Token& keyword, const OpenBlock& block) {
    Token count_token = lex_.next();
    int64_t count = 0;
    if (!detail::parse_int64(count_token.text, count)) {
      lex_.fail(keyword.line, "CHANNELS count " + quoted(count_token.text) + " of " + where(block) +
                                  " is not a whole number");
    }
    if (count < 0 || count > 6) {
      lex_.fail(keyword.line, "CHANNELS count " + std::to_string(count) + " of " + where(block) +
                                  " is out of range 0..6");
    }
    std::vector<Channel>& channels = bvh_.joints[block.joint].channels;
    for (int64_t i = 0; i < count; ++i) {
      const Token& name = lex_.peek();
      Channel channel;
      if (!channel_from_name(name.text, channel)) {
        if (name.at_end() || is_keyword(name.text)) {
          lex_.fail(keyword.line, "CHANNELS of " + where(block) + " says " + std::to_string(count) +
                                      " but lists " + std::to_string(i) + " channel names");
        }
        lex_.fail(name.line, "unknown channel name " + quoted(name.text) + " in " + where(block));
      }
      if (std::find(channels.begin(), channels.end(), channel) != channels.end()) {
        lex_.fail(name.line, std::string("channel ") + channel_name(channel) + " listed twice in " + where(block));
      }
      channels.push_back(channel);
      lex_.next();
    }
    Channel extra;
    if (channel_from_name(lex_.peek().text, extra)) {
      lex_.fail(keyword.line, "CHANNELS of " + where(block) + " says " + std::to_string(count) +
                                  " but lists more channel names");
    }
    num_channels_ += count;
  }

  // The value after `label`: "Frames: 75" and "Frames:75" both give "75"
  // (likewise "Time:"). Empty text if the file ends.
  Token value_after_label(std::string_view label, const char* missing) {
    Token t = lex_.next();
    if (t.text.size() > label.size() && t.text.substr(0, label.size()) == label) {
      return Token{t.text.substr(label.size()), t.line};
    }
    if (t.text != label) {
      lex_.fail(t.at_end() ? lex_.line() : t.line,
                std::string(missing) + ", found " + (t.at_end() ? std::string("end of file") : quoted(t.text)));
    }
    Token value = lex_.peek();
    if (value.at_end() || value.line != t.line) return Token{std::string_view(), t.line};
    lex_.next();
    return value;
  }

  void parse_motion_header() {
    Token frames_token = value_after_label("Frames:", "expected 'Frames:' after MOTION");
    const int64_t frames_line = frames_token.line;
    std::string_view frames_text = frames_token.text;
    if (frames_text.empty()) lex_.fail(frames_line, "missing frame count after 'Frames:'");
    int64_t frames = 0;
    if (!detail::parse_int64(frames_text, frames)) {
      double as_double;
      if (detail::parse_double(frames_text, as_double) && std::fabs(as_double) > 9e18) {
        lex_.fail(frames_line, "frame count " + quoted(frames_text) + " exceeds the limit of " +
                                   std::to_string(limits_.max_frames) + " (limit max_frames)");
      }
      lex_.fail(frames_line, "frame count " + quoted(frames_text) + " is not a whole number");
    }
    if (frames < 0) lex_.fail(frames_line, "frame count " + std::to_string(frames) + " is negative");
    if (frames == 0) lex_.fail(frames_line, "zero frames: the file holds no motion");
    if (frames > limits_.max_frames) {
      lex_.fail(frames_line, "frame count " + std::to_string(frames) + " exceeds the limit of " +
                                 std::to_string(limits_.max_frames) + " (limit max_frames)");
    }
    if (num_channels_ > 0 && frames > limits_.max_values / num_channels_) {
      lex_.fail(frames_line, std::to_string(frames) + " frames x " + std::to_string(num_channels_) +
                                 " channels exceeds the limit of " + std::to_string(limits_.max_values) +
                                 " values (limit max_values)");
    }
    const auto joints = static_cast<int64_t>(bvh_.joints.size());
    if (joints > 0 && frames > limits_.max_joint_frames / joints) {
      lex_.fail(frames_line, std::to_string(frames) + " frames x " + std::to_string(joints) +
                                 " joints exceeds the limit of " + std::to_string(limits_.max_joint_frames) +
                                 " joint-frames (limit max_joint_frames)");
    }
    bvh_.num_frames = frames;

    Token frame = lex_.next();
    if (frame.text != "Frame") {
      lex_.fail(frame.at_end() ? lex_.line() : frame.line,
                "expected 'Frame Time:' after the frame count, found " +
                    (frame.at_end() ? std::string("end of file") : quoted(frame.text)));
    }
    Token time_token = value_after_label("Time:", "expected 'Frame Time:' after the frame count");
    std::string_view time_text = time_token.text;
    double frame_time = 0;
    if (time_text.empty()) lex_.fail(frame.line, "missing value after 'Frame Time:'");
    if (!detail::parse_double(time_text, frame_time)) {
      lex_.fail(frame.line, "Frame Time " + quoted(time_text) + " is not a number");
    }
    if (!(frame_time > 0) || !std::isfinite(frame_time)) {
      lex_.fail(frame.line, "Frame Time must be a positive number of seconds, found " + quoted(time_text));
    }
    if (frame_time > limits_.max_frame_time) {
      lex_.fail(frame.line, "Frame Time " + quoted(time_text) + " s exceeds the limit of " +
                                std::to_string(limits_.max_frame_time) + " s per frame (limit max_frame_time)");
    }
    bvh_.frame_time = frame_time;
    values_line_ = frame.line;
  }

  std::string describe_column(int64_t index) const {
    const int64_t frame = index / num_channels_;
    int64_t column = index % num_channels_;
    for (const BvhJoint& joint : bvh_.joints) {
      if (column < static_cast<int64_t>(joint.channels.size())) {
        return "frame " + std::to_string(frame + 1) + ", " + joint.name + " " + channel_name(joint.channels[column]);
      }
      column -= static_cast<int64_t>(joint.channels.size());
    }
    return "frame " + std::to_string(frame + 1);
  }

  void parse_values() {
    std::string_view rest = lex_.rest();
    const char* p = rest.data();
    const char* const end = p + rest.size();
    int64_t line = lex_.line();
    int64_t last_value_line = values_line_;
    const int64_t expected = bvh_.num_frames * num_channels_;
    std::vector<double>& values = bvh_.values;
    // A value takes at least two bytes: never reserve more than the text can hold.
    values.reserve(static_cast<size_t>(std::min<int64_t>(expected, static_cast<int64_t>(rest.size() / 2 + 1))));
    for (int64_t i = 0; i < expected; ++i) {
      while (p < end && detail::is_blank(*p)) {
        if (*p == '\n') ++line;
        ++p;
      }
      if (p == end) report_short_motion(i, last_value_line);
      const char* start = p;
      if (*p == '+' && p + 1 < end && p[1] != '-') ++p;
      double v;
      auto [next, ec] = std::from_chars(p, end, v);
      if (next == p || (next < end && !detail::is_blank(*next)) || (ec != std::errc() && ec != std::errc::result_out_of_range)) {
        lex_.fail(line, "value " + quoted(token_at(start, end)) + " is not a number (" + describe_column(i) + ")");
      }
      if (ec == std::errc::result_out_of_range) {
        lex_.fail(line, "value " + quoted(token_at(start, end)) + " is out of range (" + describe_column(i) + ")");
      }
      if (!std::isfinite(v)) {
        lex_.fail(line, "value " + quoted(token_at(start, end)) + " is not finite (" + describe_column(i) + ")");
      }
      values.push_back(v);
      p = next;
      last_value_line = line;
    }
    while (p < end && detail::is_blank(*p)) {
      if (*p == '\n') ++line;
      ++p;
    }
    if (p < end) {
      lex_.fail(line, "extra value " + quoted(token_at(p, end)) + " after the last of " +
                          std::to_string(bvh_.num_frames) + " frames of " + std::to_string(num_channels_) +
                          " values (the Frames count or CHANNELS do not match the data)");
    }
  }

  static std::string_view token_at(const char* p, const char* end) {
    const char* q = p;
    while (q < end && !detail::is_blank(*q)) ++q;
    return std::string_view(p, static_cast<size_t>(q - p));
  }

  [[noreturn]] void report_short_motion(int64_t read, int64_t last_line) const {
    const int64_t frame = read / num_channels_;
    const int64_t have = read % num_channels_;
    const std::string frames = std::to_string(bvh_.num_frames);
    if (have > 0) {
      lex_.fail(last_line, "truncated motion: frame " + std::to_string(frame + 1) + " of " + frames + " has only " +
                               std::to_string(have) + " of " + std::to_string(num_channels_) + " values");
    }
    lex_.fail(last_line, "truncated motion: the data ends after " + std::to_string(frame) + " of " + frames +
                             " frames (" + std::to_string(num_channels_) + " values each)");
  }

  BvhLexer lex_;
  const BvhLimits& limits_;
  Bvh bvh_;
  std::unordered_set<std::string> names_;
  int64_t num_channels_ = 0;
  int64_t values_line_ = 0;
};

}  // namespace

namespace {
BvhLimits& mutable_default_limits() {
  static BvhLimits limits;
  return limits;
}
}  // namespace

const BvhLimits& default_bvh_limits() { return mutable_default_limits(); }
void set_default_bvh_limits(const BvhLimits& limits) { mutable_default_limits() = limits; }

Bvh parse_bvh(std::string_view text, const std::string& source_name, const BvhLimits& limits) {
  if (text.size() >= 3 && std::memcmp(text.data(), "\xEF\xBB\xBF", 3) == 0) text.remove_prefix(3);  // UTF-8 BOM
  // A NUL anywhere means binary content; memchr finds it far faster than the
  // parser would and names its line.
  if (const void* nul = std::memchr(text.data(), '\0', text.size())) {
    const char* at = static_cast<const char*>(nul);
    int64_t line = 1 + std::count(text.data(), at, '\n');
    throw InputError(source_name, line, "binary content: NUL byte, not a BVH text file");
  }
  return BvhParser(text, source_name, limits).parse();
}

Bvh read_bvh(const std::filesystem::path& path, const BvhLimits& limits) {
  std::string text = read_file(path);
  return parse_bvh(text, path.string(), limits);
}

}  // namespace funphase::io
