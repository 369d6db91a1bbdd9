// phases.json, the file `funphase encode` writes and `funphase decode`
// reads: its own file so that the reader can be fuzzed on its own
// (fuzz/phases_fuzz.cpp) without the rest of the codec.
#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/resample.h"
#include "funphase/runtime/tensor_values.h"
#include "funphase/train/clip_codec.h"

namespace funphase::train {
using nlohmann::json;

json clip_code_to_json(const ClipCode& code, const torch::Tensor& manifold) {
  json windows = json::array();
  for (const auto& w : code.windows) {
    if (!w.shift.defined()) throw Error("phases are only defined for FunPhase runs (this run is a Function AE)");
    windows.push_back({{"start_frame", w.start_frame},
                       {"yaw", w.yaw},
                       {"origin_x", w.origin_x},
                       {"origin_z", w.origin_z},
                       {"shift", to_doubles(w.shift)},
                       {"amplitude", to_doubles(w.amplitude)},
                       {"frequency", to_doubles(w.frequency)},
                       {"offset", to_doubles(w.offset)}});
  }
  json j{{"format", "funphase-phases"}, {"version", 1},
         {"fps", code.fps},             {"frames", code.frames},
         {"window_frames", code.window_frames},
         {"skeleton", code.skeleton},   {"windows", windows}};
  if (manifold.defined()) {
    json rows = json::array();
    for (int64_t t = 0; t < manifold.size(0); ++t) rows.push_back(to_doubles(manifold[t]));
    j["manifold"] = rows;
  }
  return j;
}

ClipCode clip_code_from_json(const json& j, const std::string& source) {
  ClipCode code;
  // Counts must be integers: 8.9 is refused, not cut to 8.
  auto integer = [&source](const json& object, const char* key) {
    const json& v = object.at(key);
    if (!v.is_number_integer()) throw InputError(source, 0, std::string("'") + key + "' must be an integer, got " + v.dump());
    return v.get<int64_t>();
  };
  try {
    if (j.value("format", "") != "funphase-phases") throw InputError(source, 0, "not a funphase phases file");
    code.fps = j.at("fps").get<double>();
    code.frames = integer(j, "frames");
    code.window_frames = integer(j, "window_frames");
    code.skeleton = integer(j, "skeleton");
    // The same bounds a BVH file gets (a frame time of at most 10 s, at most
    // kMaxResampledFrames frames): a phases file from elsewhere must not ask
    // decode for more frames than a resample may make.
    if (!(code.fps >= 0.1) || !std::isfinite(code.fps) || code.frames < 1 ||
        code.frames > data::kMaxResampledFrames || code.window_frames < 1 || code.window_frames > code.frames) {
      throw InputError(source, 0, "fps (" + std::to_string(code.fps) + "), frames (" + std::to_string(code.frames) +
                                      ") or window_frames (" + std::to_string(code.window_frames) +
                                      ") out of range: fps >= 0.1, 1 <= window_frames <= frames <= " +
                                      std::to_string(data::kMaxResampledFrames));
    }
    int64_t index = 0;
    size_t channels = 0;
    for (const auto& w : j.at("windows")) {
      WindowCode wc;
      wc.start_frame = integer(w, "start_frame");
      wc.yaw = w.at("yaw").get<double>();
      wc.origin_x = w.at("origin_x").get<double>();
      wc.origin_z = w.at("origin_z").get<double>();
      if (wc.start_frame < 0 || wc.start_frame >= code.frames || !std::isfinite(wc.yaw) ||
          !std::isfinite(wc.origin_x) || !std::isfinite(wc.origin_z)) {
        throw InputError(source, 0, "window " + std::to_string(index) + ": start_frame outside [0, frames) or a " +
                                        "non-finite yaw or origin");
      }
      if (index >= code.frames) throw InputError(source, 0, "more windows than frames");
      auto vec = [&](const char* key) {
        auto v = w.at(key).get<std::vector<double>>();
        if (channels == 0) channels = v.size();
        if (v.empty() || v.size() != channels) {
          throw InputError(source, 0, "window " + std::to_string(index) + ": '" + key + "' has " +
                                          std::to_string(v.size()) + " channels, expected " + std::to_string(channels));
        }
        for (double x : v) {
          if (!std::isfinite(x)) throw InputError(source, 0, "window " + std::to_string(index) + ": non-finite '" + key + "'");
        }
        return torch::tensor(v, torch::kFloat64).to(torch::kFloat32);
      };
      wc.shift = vec("shift");
      wc.amplitude = vec("amplitude");
      wc.frequency = vec("frequency");
      wc.offset = vec("offset");
      code.windows.push_back(std::move(wc));
      ++index;
    }
    if (code.windows.empty()) throw InputError(source, 0, "no windows");
  } catch (const json::exception& e) {
    throw InputError(source, 0, std::string("malformed phases file: ") + e.what());
  }
  return code;
}

}  // namespace funphase::train
