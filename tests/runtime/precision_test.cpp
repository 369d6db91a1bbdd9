// bf16 autocast scopes (runtime/precision.h): on inside, off outside, and no
// stale weight copies across an optimizer step.
#include "funphase/runtime/precision.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"

using namespace funphase;

TEST(Precision, ParsesTheTwoNamesAndRefusesOthers) {
  EXPECT_EQ(parse_precision("fp32"), Precision::Float32);
  EXPECT_EQ(parse_precision("bf16"), Precision::BFloat16);
  EXPECT_STREQ(precision_name(Precision::BFloat16), "bf16");
  EXPECT_THROW(parse_precision("fp16"), Error);
}

TEST(Precision, ProductsRunInBf16InsideTheScopeOnly) {
  torch::manual_seed(0);
  torch::nn::Linear lin(8, 8);
  auto x = torch::randn({3, 8});
  {
    AutocastScope scope(Precision::BFloat16, c10::DeviceType::CPU);
    EXPECT_EQ(lin(x).scalar_type(), torch::kBFloat16);
    {
      AutocastScope fp32(Precision::Float32, c10::DeviceType::CPU);  // does nothing: still bf16
      EXPECT_EQ(lin(x).scalar_type(), torch::kBFloat16);
    }
  }
  EXPECT_EQ(lin(x).scalar_type(), torch::kFloat32);
}

TEST(Precision, AWeightUpdatedBetweenScopesIsNotReadFromACache) {
  torch::manual_seed(0);
  torch::nn::Linear lin(8, 8);
  auto x = torch::randn({3, 8});
  {
    AutocastScope scope(Precision::BFloat16, c10::DeviceType::CPU);
    lin(x);
  }
  {
    torch::NoGradGuard no_grad;
    lin->weight.mul_(-1.0);  // what an optimizer step does in place
  }
  torch::Tensor bf16;
  {
    AutocastScope scope(Precision::BFloat16, c10::DeviceType::CPU);
    bf16 = lin(x).to(torch::kFloat32);
  }
  auto fp32 = lin(x);
  // bf16 keeps 8 bits of mantissa: agreement to ~1 %, not the old weight's sign.
  EXPECT_TRUE(torch::allclose(bf16, fp32, 2e-2, 2e-2)) << (bf16 - fp32).abs().max().item<double>();
}
