#include "funphase/nn/attention.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/nn/perceiver.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::nn;

TEST(Attention, MatchesTorchMultiheadAttention) {
  torch::manual_seed(0);
  const int64_t dim = 16, heads = 4;
  Attention mine(dim, heads);
  torch::nn::MultiheadAttention reference(torch::nn::MultiheadAttentionOptions(dim, heads));
  {
    torch::NoGradGuard no_grad;
    // torch packs [W_q; W_k; W_v] into in_proj_weight.
    mine->to_query->weight.copy_(reference->in_proj_weight.slice(0, 0, dim));
    mine->to_query->bias.copy_(reference->in_proj_bias.slice(0, 0, dim));
    mine->to_key_value->weight.copy_(reference->in_proj_weight.slice(0, dim, 3 * dim));
    mine->to_key_value->bias.copy_(reference->in_proj_bias.slice(0, dim, 3 * dim));
    mine->to_out->weight.copy_(reference->out_proj->weight);
    mine->to_out->bias.copy_(reference->out_proj->bias);
  }
  torch::Tensor q = torch::randn({2, 5, dim}), kv = torch::randn({2, 7, dim});
  torch::Tensor mask = torch::ones({2, 7}, torch::kBool);
  mask[1].slice(0, 4).fill_(false);
  torch::Tensor ours = mine(q, kv, mask);
  // torch's layout is [N,B,d] and its key_padding_mask is true = ignore.
  auto [theirs, weights] = reference(q.transpose(0, 1), kv.transpose(0, 1), kv.transpose(0, 1), mask.logical_not());
  EXPECT_TRUE(torch::allclose(ours, theirs.transpose(0, 1), 1e-5, 1e-6));
}

TEST(Attention, APreparedContextGivesTheSameAttentionAndGradients) {
  torch::manual_seed(1);
  const int64_t dim = 16, heads = 4;
  Attention attention(dim, heads);
  {
    torch::NoGradGuard no_grad;  // non-zero biases, so the folded bias terms count
    for (auto& p : attention->parameters()) p.uniform_(-0.5, 0.5);
  }
  attention->to(torch::kFloat64);
  auto grads = [&](const torch::Tensor& out) {
    attention->zero_grad();
    (out * out).sum().backward();
    std::vector<torch::Tensor> g;
    for (auto& p : attention->parameters()) g.push_back(p.grad().clone());
    return g;
  };
  // 3 keys x 4 heads <= 16: folded into the projections; 5 x 4 > 16: keys and values kept.
  for (const int64_t keys : {3, 5}) {
    SCOPED_TRACE(keys);
    torch::Tensor q = torch::randn({3, 11, dim}, torch::kFloat64), kv = torch::randn({3, keys, dim}, torch::kFloat64);
    torch::Tensor direct = attention(q, kv);
    auto direct_grads = grads(direct);
    PreparedContext context = attention->prepare(kv);
    EXPECT_EQ(context.folded(), keys == 3);
    torch::Tensor prepared = attention->attend(q, context);
    auto prepared_grads = grads(prepared);
    EXPECT_TRUE(torch::allclose(prepared, direct, 1e-10, 1e-12));
    for (size_t i = 0; i < direct_grads.size(); ++i) {
      EXPECT_TRUE(torch::allclose(prepared_grads[i], direct_grads[i], 1e-9, 1e-11)) << "parameter " << i;
    }
  }
}

TEST(Attention, MaskedKeysHaveNoInfluence) {
  torch::manual_seed(1);
  Attention attention(8, 2);
  torch::Tensor q = torch::randn({1, 3, 8}), kv = torch::randn({1, 6, 8});
  torch::Tensor mask = torch::tensor({{true, true, true, false, true, false}});
  torch::Tensor changed = kv.clone();
  changed[0][3].fill_(100.0);
  changed[0][5].fill_(-7.0);
  EXPECT_TRUE(torch::allclose(attention(q, kv, mask), attention(q, changed, mask), 0, 1e-6));
  EXPECT_FALSE(torch::allclose(attention(q, kv), attention(q, changed), 0, 1e-3));
}

TEST(Attention, BlockGradientsMatchFiniteDifferences) {
  torch::manual_seed(2);
  TransformerBlock block(8, 2, 2.0, /*cross=*/true);
  xavier_init(*block);
  block->to(torch::kFloat64);
  torch::Tensor context = torch::randn({1, 4, 8}, torch::kFloat64);
  funphase::testing::expect_gradient_matches([&](const torch::Tensor& x) { return block(x, context); },
                                   torch::randn({1, 3, 8}), 1e-6, 1e-6);
  TransformerBlock self(8, 2, 2.0, /*cross=*/false);
  self->to(torch::kFloat64);
  funphase::testing::expect_gradient_matches([&](const torch::Tensor& x) { return self(x); }, torch::randn({1, 3, 8}), 1e-6,
                                   1e-6);
}

// With the MLP branch silenced (its last layer zero), a self block in
// training mode is x + D(a): every element of the output minus x is 0 or
// a / (1 - p), where a = eval output - x; in eval mode, and at p = 0 in
// training mode, dropout is the identity and draws nothing.
TEST(Attention, ResidualDropoutZeroesAndRescalesTheBranchInTrainingOnly) {
  torch::manual_seed(3);
  TransformerBlock block(8, 2, 2.0, /*cross=*/false);
  xavier_init(*block);
  torch::NoGradGuard no_grad;
  for (auto& p : block->named_parameters()) {
    if (p.key().rfind("mlp.fc2.", 0) == 0) p.value().zero_();
  }
  const torch::Tensor x = torch::randn({2, 32, 8});
  block->eval();
  const torch::Tensor branch = block(x) - x;
  block->train();
  EXPECT_TRUE(torch::equal(block(x), x + branch)) << "p = 0 in training mode is the identity";
  torch::manual_seed(11);
  const torch::Tensor untouched = torch::rand({4});
  torch::manual_seed(11);
  block(x);
  EXPECT_TRUE(torch::equal(torch::rand({4}), untouched)) << "p = 0 draws nothing from torch's generator";

  block->set_dropout(0.25);
  EXPECT_DOUBLE_EQ(block->dropout(), 0.25);
  const torch::Tensor dropped = block(x) - x;
  const torch::Tensor zero = dropped.abs() < 1e-7;
  const torch::Tensor scaled = (dropped - branch / 0.75).abs() < 1e-5;
  EXPECT_TRUE(zero.logical_or(scaled).all().item<bool>()) << "each element is 0 or the branch / (1 - p)";
  const double dropped_share = zero.to(torch::kFloat64).mean().item<double>();
  EXPECT_GT(dropped_share, 0.18) << "512 elements, p = 0.25";
  EXPECT_LT(dropped_share, 0.32);
  block->eval();
  EXPECT_TRUE(torch::allclose(block(x), x + branch, 0, 1e-6)) << "eval mode drops nothing";
  EXPECT_THROW(block->set_dropout(1.0), c10::Error);
}

TEST(Perceiver, ShapesAndQueryIndependence) {
  torch::manual_seed(3);
  PerceiverEncoder encoder(16, 5, 2, 1, 4, 2.0);
  EXPECT_EQ(encoder(torch::randn({3, 11, 16})).sizes(), torch::IntArrayRef({3, 5, 16}));
  EXPECT_NEAR(encoder->latents.std().item<double>(), 0.01, 0.005);
  PerceiverDecoder decoder(16, 2, 4, 2.0, 6);
  torch::Tensor latents = torch::randn({3, 5, 16}), queries = torch::randn({3, 9, 16});
  torch::Tensor all = decoder(queries, latents);
  EXPECT_EQ(all.sizes(), torch::IntArrayRef({3, 9, 6}));
  // Queries never attend to each other: a subset decodes to the same rows.
  torch::Tensor subset = decoder(queries.slice(1, 2, 5), latents);
  EXPECT_TRUE(torch::allclose(subset, all.slice(1, 2, 5), 1e-5, 1e-6));
}
