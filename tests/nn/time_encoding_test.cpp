#include "funphase/nn/time_encoding.h"

#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"

using namespace funphase;
using namespace funphase::nn;

TEST(FourierTimeEncoding, RejectsBadRanges) {
  { EXPECT_THROW(FourierTimeEncoding(0, 1.0, 2.0), Error); }
  { EXPECT_THROW(FourierTimeEncoding(3, 0.0, 2.0), Error); }
  { EXPECT_THROW(FourierTimeEncoding(3, 2.0, 1.0), Error); }
}

TEST(FourierTimeEncoding, GeometricFrequencies) {
  FourierTimeEncoding enc(3, 1.0, 4.0);
  EXPECT_EQ(enc.dim(), 6);
  EXPECT_TRUE(torch::allclose(enc.frequencies(), torch::tensor({1.0, 2.0, 4.0}, torch::kFloat64)));
  EXPECT_DOUBLE_EQ(FourierTimeEncoding(1, 3.0, 9.0).frequencies()[0].item<double>(), 3.0);
}

TEST(FourierTimeEncoding, KnownValues) {
  FourierTimeEncoding enc(3, 1.0, 4.0);
  // t = 0: sines 0, cosines 1, interleaved.
  torch::Tensor at_zero = enc(torch::zeros({1}, torch::kFloat64));
  EXPECT_TRUE(torch::allclose(at_zero, torch::tensor({{0.0, 1.0, 0.0, 1.0, 0.0, 1.0}}, torch::kFloat64)));
  // t = 1/8 s: angles 2π·{1,2,4}/8 = π/4, π/2, π.
  torch::Tensor eighth = enc(torch::full({1}, 0.125, torch::kFloat64))[0];
  const double h = std::sqrt(0.5);
  EXPECT_TRUE(torch::allclose(eighth, torch::tensor({h, h, 1.0, 0.0, 0.0, -1.0}, torch::kFloat64), 0, 1e-12))
      << eighth;
  // Shape [..] -> [.., 2K], dtype kept.
  torch::Tensor batch = enc(torch::rand({2, 5}));
  EXPECT_EQ(batch.sizes(), torch::IntArrayRef({2, 5, 6}));
  EXPECT_EQ(batch.scalar_type(), torch::kFloat32);
}
