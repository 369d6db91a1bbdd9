#include "funphase/runtime/safetensors.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include "funphase/core/atomic_file.h"
#include "support/test_paths.h"

using namespace funphase;
using funphase::testing::error_message;
using funphase::testing::temp_dir;

namespace {

std::string le_u64(uint64_t v) {
  std::string s;
  for (int i = 0; i < 8; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  return s;
}

// A file from a header text and raw data bytes, as another writer would lay it out.
std::filesystem::path write_raw(const std::filesystem::path& dir, const std::string& header, const std::string& data) {
  auto path = dir / "raw.safetensors";
  write_text_atomically(path, le_u64(header.size()) + header + data);
  return path;
}

}  // namespace

TEST(Safetensors, WritesTheLayoutByteForByte) {
  auto dir = temp_dir("st_bytes");
  auto path = dir / "a.safetensors";
  write_safetensors(path, {{"a", torch::tensor({1.0f, -2.0f})}});
  const std::string json = R"({"a":{"data_offsets":[0,8],"dtype":"F32","shape":[2]}})";  // 54 characters
  const std::string padded = json + std::string(2, ' ');                                      // to 56, 8-aligned
  // 1.0f = 0x3f800000, -2.0f = 0xc0000000, little-endian.
  const std::string data("\x00\x00\x80\x3f\x00\x00\x00\xc0", 8);
  EXPECT_EQ(read_file(path), le_u64(56) + padded + data);
  std::filesystem::remove_all(dir);
}

TEST(Safetensors, RoundTripsEveryDtypeShapeOrderAndMetadata) {
  auto dir = temp_dir("st_round");
  auto path = dir / "all.safetensors";
  torch::manual_seed(3);
  NamedTensors in = {
      {"z.f64", torch::randn({2, 3}, torch::kFloat64)},
      {"a.f32", torch::randn({4, 1, 2})},
      {"f16", torch::randn({5}).to(torch::kHalf)},
      {"bf16", torch::randn({3, 2}).to(torch::kBFloat16)},
      {"i64", torch::tensor({-(int64_t{1} << 40), int64_t{7}})},
      {"i32", torch::tensor({-5, 6}, torch::kInt32)},
      {"i16", torch::tensor({-300, 2}, torch::kInt16)},
      {"i8", torch::tensor({-8, 9}, torch::kInt8)},
      {"u8", torch::tensor({250, 1}, torch::kUInt8)},
      {"bool", torch::tensor({true, false, true})},
      {"scalar", torch::tensor(2.5)},
      {"empty", torch::zeros({0, 3})},
      {"strided", torch::arange(12, torch::kFloat32).view({3, 4}).t()},  // not contiguous
  };
  write_safetensors(path, in, {{"format", "pt"}, {"config", "{\"preset\":\"small\"}"}});
  SafetensorsFile out = read_safetensors(path);
  ASSERT_EQ(out.tensors.size(), in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    SCOPED_TRACE(in[i].first);
    EXPECT_EQ(out.tensors[i].first, in[i].first);  // data order = write order
    EXPECT_EQ(out.tensors[i].second.scalar_type(), in[i].second.scalar_type());
    EXPECT_EQ(out.tensors[i].second.sizes(), in[i].second.sizes());
    EXPECT_TRUE(torch::equal(out.tensors[i].second, in[i].second));
  }
  EXPECT_EQ(out.metadata.at("format"), "pt");
  EXPECT_EQ(out.metadata.at("config"), "{\"preset\":\"small\"}");
  std::filesystem::remove_all(dir);
}

TEST(Safetensors, ReadsAnotherWritersUnpaddedHeaderInOffsetOrder) {
  auto dir = temp_dir("st_other");
  // Keys out of data order, no padding, a second tensor before the first in the JSON.
  const std::string header =
      R"({"second":{"dtype":"U8","shape":[1],"data_offsets":[2,3]},"first":{"dtype":"I16","shape":[],"data_offsets":[0,2]}})";
  SafetensorsFile f = read_safetensors(write_raw(dir, header, std::string("\x01\x02\x07", 3)));
  ASSERT_EQ(f.tensors.size(), 2u);
  EXPECT_EQ(f.tensors[0].first, "first");
  EXPECT_EQ(f.tensors[0].second.item<int16_t>(), 0x0201);
  EXPECT_EQ(f.tensors[1].first, "second");
  EXPECT_EQ(f.tensors[1].second[0].item<uint8_t>(), 7);
  std::filesystem::remove_all(dir);
}

TEST(Safetensors, MalformedFilesAreRefusedNamingFileAndTensor) {
  auto dir = temp_dir("st_bad");
  auto read = [&](const std::string& header, const std::string& data) {
    return error_message([&] { read_safetensors(write_raw(dir, header, data)); });
  };
  const std::string four(4, '\0');
  auto one = [](const std::string& dtype, const std::string& shape, const std::string& offsets) {
    return R"({"w":{"dtype":")" + dtype + R"(","shape":)" + shape + R"(,"data_offsets":)" + offsets + "}}";
  };
  EXPECT_NE(read(one("F32", "[1]", "[0,4]"), four.substr(0, 3)).find("tensor 'w' ends at byte 4 of a 3-byte"),
            std::string::npos);
  EXPECT_NE(read(one("F33", "[1]", "[0,4]"), four).find("tensor 'w': unsupported dtype \"F33\""), std::string::npos);
  EXPECT_NE(read(one("F32", "[2]", "[0,4]"), four).find("do not hold shape [2] of F32"), std::string::npos);
  EXPECT_NE(read(one("F32", "[-1]", "[0,4]"), four).find("non-negative"), std::string::npos);
  EXPECT_NE(read(one("U8", "[2]", "[2,4]"), four).find("leaving a gap after byte 0"), std::string::npos);
  EXPECT_NE(read(one("U8", "[2]", "[0,2]"), four).find("2 bytes after the last tensor"), std::string::npos);
  EXPECT_NE(read(R"({"a":{"dtype":"U8","shape":[2],"data_offsets":[0,2]},"b":{"dtype":"U8","shape":[2],"data_offsets":[1,3]}})",
                 four.substr(0, 3))
                .find("tensor 'b' starts at byte 1 of the data, overlapping"),
            std::string::npos);
  EXPECT_NE(read(R"({"w":{"dtype":"U8","shape":[1],"data_offsets":[0,1],"extra":1}})", "x").find("unknown key 'extra'"),
            std::string::npos);
  EXPECT_NE(read("[1,2]", "").find("must be a JSON object"), std::string::npos);
  EXPECT_NE(read("{not json", "").find("header is not JSON"), std::string::npos);
  EXPECT_NE(read(R"({"__metadata__":{"k":1}})", "").find("__metadata__.k must be a string"), std::string::npos);

  // A header length beyond the file, and a file too short for one.
  auto path = dir / "short.safetensors";
  write_text_atomically(path, le_u64(1000) + "{}");
  std::string message = error_message([&] { read_safetensors(path); });
  EXPECT_NE(message.find(path.string()), std::string::npos);
  EXPECT_NE(message.find("header of 1000 bytes does not fit"), std::string::npos);
  write_text_atomically(path, "abc");
  EXPECT_NE(error_message([&] { read_safetensors(path); }).find("not a safetensors file"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Safetensors, RefusedWritesLeaveTheFileAsItWas) {
  auto dir = temp_dir("st_write");
  auto path = dir / "keep.safetensors";
  write_safetensors(path, {{"a", torch::ones({2})}});
  const std::string before = read_file(path);
  EXPECT_NE(error_message([&] { write_safetensors(path, {{"a", torch::ones({1})}, {"a", torch::ones({1})}}); })
                .find("tensor name 'a' is empty, reserved or repeated"),
            std::string::npos);
  EXPECT_NE(error_message([&] { write_safetensors(path, {{"c", torch::ones({2}, torch::kComplexFloat)}}); })
                .find("tensor 'c' has dtype ComplexFloat"),
            std::string::npos);
  EXPECT_NE(error_message([&] { write_safetensors(path, {{"__metadata__", torch::ones({1})}}); }).find("reserved"),
            std::string::npos);
  EXPECT_EQ(read_file(path), before);
  std::filesystem::remove_all(dir);
}
