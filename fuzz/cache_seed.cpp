// Writes a seed for fuzz_cache: two small valid clips as the decoder reads
// them (a 3-joint chain, 4 and 2 frames, labels and an End Site), so the
// fuzzer starts from the format's real structure.
#include <fstream>
#include <iostream>

#include <torch/torch.h>

#include "funphase/data/cache.h"

int main(int argc, char** argv) {
  using namespace funphase;
  if (argc != 2) {
    std::cerr << "usage: cache_seed OUT_FILE\n";
    return 1;
  }
  std::vector<data::Clip> clips;
  for (int64_t frames : {4, 2}) {
    data::Clip c;
    c.name = "seed" + std::to_string(frames);
    c.source = "seed.bvh";
    c.fps = 30;
    c.skeleton.names = {"Hips", "Spine", "Head"};
    c.skeleton.parents = {-1, 0, 1};
    c.skeleton.offsets = {{0, 90, 0}, {0, 10, 0}, {0, 20, 0}};
    c.skeleton.euler_orders = {"ZXY", "ZXY", "YXZ"};
    c.skeleton.end_sites = {{}, {}, {{0, 5, 0}}};
    c.labels = {{"style", "happy"}};
    c.rotations = torch::zeros({frames, 3, 4});
    c.rotations.select(2, 0).fill_(1.0);
    c.root_positions = torch::rand({frames, 3});
    clips.push_back(c);
  }
  std::ofstream(argv[1], std::ios::binary) << data::encode_clips(clips);
  return 0;
}
