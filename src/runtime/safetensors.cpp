#include "funphase/runtime/safetensors.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <set>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "safetensors data is little-endian; this build writes tensor memory as it is");

namespace funphase {
namespace {

struct DtypeName {
  const char* name;
  at::ScalarType type;
};

constexpr DtypeName kDtypes[] = {
    {"F64", at::kDouble}, {"F32", at::kFloat}, {"F16", at::kHalf}, {"BF16", at::kBFloat16}, {"I64", at::kLong},
    {"I32", at::kInt},    {"I16", at::kShort}, {"I8", at::kChar},  {"U8", at::kByte},       {"BOOL", at::kBool},
};

const char* dtype_name(at::ScalarType type) {
  for (const auto& d : kDtypes) {
    if (d.type == type) return d.name;
  }
  return nullptr;
}

bool dtype_from_name(const std::string& name, at::ScalarType& type) {
  for (const auto& d : kDtypes) {
    if (name == d.name) {
      type = d.type;
      return true;
    }
  }
  return false;
}

void put_u64(std::string& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

uint64_t get_u64(const std::string& bytes) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(bytes[static_cast<size_t>(i)]);
  return v;
}

struct Entry {
  std::string name;
  at::ScalarType type;
  std::vector<int64_t> shape;
  uint64_t begin, end;
};

// One header entry, checked: its keys, dtype, shape and offsets.
Entry parse_entry(const std::string& where, const std::string& name, const nlohmann::json& value) {
  auto bad = [&](const std::string& problem) { return Error(where + ": tensor '" + name + "': " + problem); };
  if (!value.is_object()) throw bad("expected an object, got " + std::string(value.type_name()));
  for (const auto& item : value.items()) {
    if (item.key() != "dtype" && item.key() != "shape" && item.key() != "data_offsets") {
      throw bad("unknown key '" + item.key() + "'");
    }
  }
  if (!value.contains("dtype") || !value.contains("shape") || !value.contains("data_offsets")) {
    throw bad("needs dtype, shape and data_offsets");
  }
  Entry e{name, at::kFloat, {}, 0, 0};
  const auto& dtype = value["dtype"];
  if (!dtype.is_string() || !dtype_from_name(dtype.get<std::string>(), e.type)) {
    throw bad("unsupported dtype " + dtype.dump() + " (F64 F32 F16 BF16 I64 I32 I16 I8 U8 BOOL)");
  }
  const auto& shape = value["shape"];
  if (!shape.is_array()) throw bad("shape must be an array");
  uint64_t count = 1;
  for (const auto& d : shape) {
    if (!d.is_number_unsigned()) throw bad("shape entries must be non-negative integers, got " + shape.dump());
    const uint64_t size = d.get<uint64_t>();
    if (size > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()) ||
        (size != 0 && count > std::numeric_limits<uint64_t>::max() / size)) {
      throw bad("shape " + shape.dump() + " is too large");
    }
    count *= size;
    e.shape.push_back(static_cast<int64_t>(size));
  }
  const auto& offsets = value["data_offsets"];
  if (!offsets.is_array() || offsets.size() != 2 || !offsets[0].is_number_unsigned() ||
      !offsets[1].is_number_unsigned()) {
    throw bad("data_offsets must be two non-negative integers, got " + offsets.dump());
  }
  e.begin = offsets[0].get<uint64_t>();
  e.end = offsets[1].get<uint64_t>();
  const uint64_t item = c10::elementSize(e.type);
  if (e.end < e.begin || count > std::numeric_limits<uint64_t>::max() / item || e.end - e.begin != count * item) {
    throw bad("data_offsets " + offsets.dump() + " do not hold shape " + shape.dump() + " of " +
              dtype.get<std::string>());
  }
  return e;
}

}  // namespace

void write_safetensors(const std::filesystem::path& path, const NamedTensors& tensors,
                       const std::map<std::string, std::string>& metadata) {
  const std::string where = path.string();
  nlohmann::json header = nlohmann::json::object();
  std::vector<at::Tensor> data;
  std::set<std::string> names;
  uint64_t offset = 0;
  for (const auto& [name, tensor] : tensors) {
    if (name.empty() || name == "__metadata__" || !names.insert(name).second) {
      throw Error(where + ": tensor name '" + name + "' is empty, reserved or repeated");
    }
    if (!tensor.defined()) throw Error(where + ": tensor '" + name + "' is undefined");
    const char* dtype = dtype_name(tensor.scalar_type());
    if (!dtype) {
      throw Error(where + ": tensor '" + name + "' has dtype " + std::string(c10::toString(tensor.scalar_type())) +
                  ", which safetensors does not store here");
    }
    at::Tensor flat = tensor.detach().to(at::kCPU).contiguous();
    const uint64_t bytes = static_cast<uint64_t>(flat.numel()) * flat.element_size();
    header[name] = {{"dtype", dtype}, {"shape", flat.sizes().vec()}, {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
    data.push_back(flat);
  }
  if (!metadata.empty()) header["__metadata__"] = metadata;
  std::string text;
  try {
    text = header.dump();
  } catch (const nlohmann::json::exception& e) {  // a name or metadata that is not UTF-8
    throw Error(where + ": tensor names and metadata must be UTF-8 text: " + e.what());
  }
  // Pad with spaces so the data starts 8-byte aligned, as the reference writer does.
  text.append((8 - text.size() % 8) % 8, ' ');
  std::string prefix;
  put_u64(prefix, text.size());
  write_file_atomically(path, [&](std::ostream& out) {
    out.write(prefix.data(), static_cast<std::streamsize>(prefix.size()));
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    for (const auto& t : data) {
      out.write(static_cast<const char*>(t.data_ptr()), static_cast<std::streamsize>(t.numel() * t.element_size()));
    }
  });
}

SafetensorsFile read_safetensors(const std::filesystem::path& path) {
  const std::string where = path.string();
  const std::string bytes = read_file(path);
  if (bytes.size() < 8) throw Error(where + ": not a safetensors file (" + std::to_string(bytes.size()) + " bytes)");
  const uint64_t header_size = get_u64(bytes);
  if (header_size > kMaxSafetensorsHeader || header_size > bytes.size() - 8) {
    throw Error(where + ": header of " + std::to_string(header_size) + " bytes does not fit the file's " +
                std::to_string(bytes.size()) + " bytes (or the 100 MB limit)");
  }
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.substr(8, header_size));
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": header is not JSON: " + e.what());
  }
  if (!header.is_object()) throw Error(where + ": header must be a JSON object");

  SafetensorsFile file;
  std::vector<Entry> entries;
  for (const auto& item : header.items()) {
    if (item.key() == "__metadata__") {
      if (!item.value().is_object()) throw Error(where + ": __metadata__ must be an object of strings");
      for (const auto& m : item.value().items()) {
        if (!m.value().is_string()) throw Error(where + ": __metadata__." + m.key() + " must be a string");
        file.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    entries.push_back(parse_entry(where, item.key(), item.value()));
  }
  std::stable_sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return a.begin != b.begin ? a.begin < b.begin : a.end < b.end;
  });
  const uint64_t data_size = bytes.size() - 8 - header_size;
  uint64_t expected = 0;
  for (const auto& e : entries) {
    if (e.begin != expected) {
      throw Error(where + ": tensor '" + e.name + "' starts at byte " + std::to_string(e.begin) + " of the data, " +
                  (e.begin < expected ? "overlapping the one before" : "leaving a gap after byte " +
                                                                           std::to_string(expected)));
    }
    if (e.end > data_size) {
      throw Error(where + ": tensor '" + e.name + "' ends at byte " + std::to_string(e.end) + " of a " +
                  std::to_string(data_size) + "-byte data section (file truncated?)");
    }
    expected = e.end;
  }
  if (expected != data_size) {
    throw Error(where + ": " + std::to_string(data_size - expected) + " bytes after the last tensor");
  }
  const char* data = bytes.data() + 8 + header_size;
  for (const auto& e : entries) {
    at::Tensor t = torch::empty(e.shape, torch::TensorOptions().dtype(e.type));
    if (e.end > e.begin) std::memcpy(t.data_ptr(), data + e.begin, e.end - e.begin);
    file.tensors.emplace_back(e.name, t);
  }
  return file;
}

}  // namespace funphase
