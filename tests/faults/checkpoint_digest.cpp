// checkpoint_digest CHECKPOINT: prints the stored step and a digest of the
// model's weights (every tensor of the "model" archive, by name in sorted
// order: its name, shape and bytes). Two checkpoints with equal digests hold
// the same weights bit for bit. The file bytes themselves cannot be compared:
// LibTorch keys the optimizer state by tensor addresses, which differ between
// processes.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <torch/serialize.h>
#include <torch/torch.h>

#include "funphase/core/checksum.h"

namespace {

// Chained checksum (core/checksum.h) over names, shapes and bytes.
struct Digest {
  uint64_t h = funphase::checksum(nullptr, 0);
  void add(const void* data, size_t size) { h = funphase::checksum(static_cast<const char*>(data), size, h); }
  void add(const std::string& s) { add(s.data(), s.size()); }
};

void digest(torch::serialize::InputArchive& archive, const std::string& prefix, Digest& d, int64_t& tensors) {
  std::vector<std::string> keys = archive.keys();
  std::sort(keys.begin(), keys.end());
  for (const auto& key : keys) {
    torch::serialize::InputArchive sub;
    if (archive.try_read(key, sub)) {
      digest(sub, prefix + key + ".", d, tensors);
      continue;
    }
    torch::Tensor t;
    if (!archive.try_read(key, t) && !archive.try_read(key, t, /*is_buffer=*/true)) continue;
    t = t.contiguous().cpu();
    d.add(prefix + key);
    for (int64_t s : t.sizes()) d.add(&s, sizeof s);
    d.add(t.data_ptr(), t.numel() * t.element_size());
    ++tensors;
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: checkpoint_digest CHECKPOINT\n");
    return 2;
  }
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(argv[1]);
    torch::serialize::InputArchive model;
    archive.read("model", model);
    torch::Tensor step;
    archive.read("step", step);
    Digest d;
    int64_t tensors = 0;
    digest(model, "", d, tensors);
    std::printf("step %lld, %lld tensors, weights %016llx\n", static_cast<long long>(step.item<int64_t>()),
                static_cast<long long>(tensors), static_cast<unsigned long long>(d.h));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "checkpoint_digest: %s: %s\n", argv[1], e.what());
    return 1;
  }
}
