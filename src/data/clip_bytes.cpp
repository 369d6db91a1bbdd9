// Clips to bytes and back (the payload of the clip cache).
#include <torch/torch.h>

#include "byte_codec.h"
#include "funphase/core/error.h"
#include "funphase/data/cache.h"

namespace funphase::data {
namespace {

using codec::ByteReader;
using codec::ByteWriter;

void put_vec3(ByteWriter& w, const motion::Vec3& v) {
  for (double x : v) w.put<double>(x);
}
motion::Vec3 get_vec3(ByteReader& r) {
  motion::Vec3 v;
  for (double& x : v) x = r.get<double>();
  return v;
}

void put_floats(ByteWriter& w, const torch::Tensor& t) {
  torch::Tensor c = t.to(torch::kFloat32).contiguous();
  w.put<uint64_t>(c.numel());
  w.put_raw(c.data_ptr<float>(), c.numel() * sizeof(float));
}
// The bytes are taken (and so bounds-checked) before anything is allocated:
// a corrupt count must fail as "ends early", not as a huge allocation.
torch::Tensor get_floats(ByteReader& r, std::vector<int64_t> shape) {
  const uint64_t n = r.get<uint64_t>();
  uint64_t expected = 1;
  for (int64_t s : shape) {
    if (s <= 0 || expected > r.remaining() / static_cast<uint64_t>(s))
      throw Error("tensor of shape larger than the payload (corrupt cache)");
    expected *= static_cast<uint64_t>(s);
  }
  if (n != expected) throw Error("tensor size does not match the clip's shape");
  if (n > r.remaining() / sizeof(float)) throw Error("payload ends early (a tensor of " + std::to_string(n) + " floats)");
  const char* bytes = r.take(n * sizeof(float));
  torch::Tensor t = torch::empty(shape, torch::kFloat32);
  std::memcpy(t.data_ptr<float>(), bytes, n * sizeof(float));
  return t;
}

}  // namespace

std::string encode_clips(const std::vector<Clip>& clips) {
  ByteWriter w;
  w.put<uint64_t>(clips.size());
  for (const Clip& c : clips) {
    w.put_string(c.name);
    w.put_string(c.source);
    w.put_string(c.predefined_split);
    w.put<double>(c.fps);
    const motion::Skeleton& s = c.skeleton;
    w.put<uint64_t>(s.names.size());
    for (size_t j = 0; j < s.names.size(); ++j) {
      w.put_string(s.names[j]);
      w.put<int64_t>(s.parents[j]);
      put_vec3(w, s.offsets[j]);
      w.put_string(s.euler_orders[j]);
      w.put<uint64_t>(s.end_sites[j].size());
      for (const auto& e : s.end_sites[j]) put_vec3(w, e);
    }
    w.put<uint64_t>(c.labels.size());
    for (const auto& [k, v] : c.labels) {
      w.put_string(k);
      w.put_string(v);
    }
    w.put<int64_t>(c.num_frames());
    put_floats(w, c.rotations);
    put_floats(w, c.root_positions);
  }
  return std::move(w.bytes());
}

std::vector<Clip> decode_clips(const std::string& bytes) { return decode_clips(bytes.data(), bytes.size()); }

std::vector<Clip> decode_clips(const char* data, size_t size) {
  ByteReader r(data, size);
  const uint64_t count = r.get<uint64_t>();
  // Each clip takes well over 8 bytes: a bigger count is corruption.
  if (count > size / 8) throw Error("clip count is implausible");
  std::vector<Clip> clips;  // grown as clips decode: a count is only a claim until then
  for (uint64_t i = 0; i < count; ++i) {
    Clip c;
    c.name = r.get_string();
    c.source = r.get_string();
    c.predefined_split = r.get_string();
    c.fps = r.get<double>();
    const uint64_t joints = r.get<uint64_t>();
    if (joints == 0 || joints > size) throw Error("joint count is implausible");
    motion::Skeleton& s = c.skeleton;
    for (uint64_t j = 0; j < joints; ++j) {
      s.names.push_back(r.get_string());
      s.parents.push_back(r.get<int64_t>());
      s.offsets.push_back(get_vec3(r));
      s.euler_orders.push_back(r.get_string());
      const uint64_t ends = r.get<uint64_t>();
      if (ends > size) throw Error("end site count is implausible");
      s.end_sites.emplace_back();
      for (uint64_t e = 0; e < ends; ++e) s.end_sites.back().push_back(get_vec3(r));
    }
    const uint64_t labels = r.get<uint64_t>();
    if (labels > size) throw Error("label count is implausible");
    for (uint64_t l = 0; l < labels; ++l) {
      std::string k = r.get_string();
      c.labels[k] = r.get_string();
    }
    const int64_t frames = r.get<int64_t>();
    if (frames <= 0 || static_cast<uint64_t>(frames) > size) throw Error("frame count is implausible");
    c.rotations = get_floats(r, {frames, static_cast<int64_t>(joints), 4});
    c.root_positions = get_floats(r, {frames, 3});
    validate_clip(c);
    clips.push_back(std::move(c));
  }
  if (!r.done()) throw Error("payload has bytes after the last clip");
  return clips;
}

}  // namespace funphase::data
