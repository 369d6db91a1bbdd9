// Tensors in the safetensors layout (huggingface's format), readable by any
// LibTorch version, by Python's `safetensors.torch.load_file`, and by nothing
// that executes code:
//
//   bytes 0..7   N, the header's length, unsigned 64-bit little-endian
//   bytes 8..8+N a JSON object: per tensor name {"dtype": "F32",
//                "shape": [2, 3], "data_offsets": [begin, end]}, offsets in
//                bytes into the data; optional "__metadata__": {str: str}
//   then         the data: each tensor's values, row-major, little-endian,
//                laid end to end with no gaps, in the order of their offsets
//
// Dtypes: F64 F32 F16 BF16 I64 I32 I16 I8 U8 BOOL. Tensors are written from
// any device and read to the CPU. funphase uses this for weights that must
// travel between LibTorch versions and to Python (bench/python_peer).
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <ATen/core/Tensor.h>

namespace funphase {

// Name -> tensor, in the order they are written (and, on reading, in the
// order of their data offsets).
using NamedTensors = std::vector<std::pair<std::string, at::Tensor>>;

struct SafetensorsFile {
  NamedTensors tensors;
  std::map<std::string, std::string> metadata;  // the "__metadata__" object; empty when absent
};

// Largest header read_safetensors accepts (the format's own limit is 100 MB).
inline constexpr uint64_t kMaxSafetensorsHeader = uint64_t{100} << 20;

// Writes `tensors` (names unique and non-empty, none named "__metadata__";
// dtypes above) and `metadata` atomically to `path` (temporary file, then
// rename). Throws funphase::Error naming the file and the tensor on a bad
// name, an unsupported dtype or a failed write; `path` is then unchanged.
void write_safetensors(const std::filesystem::path& path, const NamedTensors& tensors,
                       const std::map<std::string, std::string>& metadata = {});

// Reads a whole file. Throws funphase::Error naming the file and, where there
// is one, the tensor, when the file is shorter than its header says, the
// header is not a JSON object of the layout above, a dtype is unknown, a
// shape's size does not match its byte range, or the ranges do not tile the
// data exactly (gaps, overlaps, bytes left over).
SafetensorsFile read_safetensors(const std::filesystem::path& path);

}  // namespace funphase
