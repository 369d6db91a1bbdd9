// The FunPhase training objective (paper Eq. 8):
//   L = w_rot·L_rot + w_root·L_root + w_fk·L_FK + w_foot·L_foot (+ w_vel·L_vel)
// The paper's weights are 0.5, 0.5, 0.5, 0.5·0.01; the defaults here differ
// in w_fk (50, below) and add w_vel = 0.
//
// Units: L_rot is the mean geodesic angle (radians); L_root the MSE of the
// normalised root positions; L_FK the MSE of global joint positions in
// METRES (cm / 100, so that it is of the same order as the other terms);
// L_foot the squared horizontal speed (m/s) of predicted feet on frames where
// the target foot is in contact, plus the squared depth (m) of predicted feet
// below the target's ground. Eq. 7 as printed (FP of the target minus FS of
// the prediction) is not a usable loss; this is the reading the reference
// notes give.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/types.h>

#include "funphase/motion/skeleton.h"
#include "funphase/nn/phase_layer.h"

namespace funphase::train {

struct LossWeights {
  double rotation = 0.5;
  double root = 0.5;
  // The paper's 0.5 on an FK term in m² leaves it nearly free (about 4 % of
  // the objective at 19 cm errors); 50 (the same term in cm²/200) measured
  // better on joint positions, at some cost in rotation (docs/fidelity.md).
  double fk = 50.0;
  double foot = 0.005;
  // Not in the paper: the squared error of joint velocities between
  // consecutive queries (m/s)², which ties neighbouring decoded times together
  // (queries otherwise never see each other). 0 = off.
  double velocity = 0.0;
  // Not in the paper: phase consistency (phase_consistency_loss below) between
  // each training window and a second window of its clip moved by Δt. 0 = off
  // (the trainer then encodes no second window).
  double phase = 0.0;
};

struct LossTerms {
  torch::Tensor total, rotation, root, fk, foot, velocity;  // scalars
  torch::Tensor pred_positions;                   // [B,Q,J,3] cm: FK of the prediction
};

// Everything the loss needs for one batch of decoded queries. Q query times
// per window (sorted ascending), all J joints of the padded skeleton.
struct LossInputs {
  torch::Tensor pred_rot6d;       // [B,Q,Jq,6] decoded rotations of the queried joints
  torch::Tensor pred_root;        // [B,Q,3] decoded root, normalised units
  torch::Tensor target_rot6d;     // [B,Q,J,6] ground truth at the query times, all joints
  torch::Tensor target_root;      // [B,Q,3] normalised units
  torch::Tensor target_positions; // [B,Q,J,3] cm, global (canonical window frame)
  torch::Tensor query_joints;     // [Jq] int64 indices of the decoded joints into J
  torch::Tensor query_times;      // [B,Q] seconds
  torch::Tensor joint_mask;       // [B,J] bool
  torch::Tensor offsets;          // [B,J,3] cm
  torch::Tensor root_mean;        // [3] or [B,1,3] cm, for de-normalising the root
  torch::Tensor root_std;         // [3] or [B,1,3] cm
  // [B] or undefined (1): each window's position errors in the FK and
  // velocity terms are multiplied by it, so that skeletons of different sizes
  // weigh alike (skeleton_position_scales).
  torch::Tensor position_scale;
  torch::Tensor skeleton_index;   // [B] int64 into `parents` / `feet`
  // Per skeleton: parents padded to J (padding joints hang off joint 0) and
  // foot joint indices.
  std::vector<std::vector<int64_t>> parents;
  std::vector<std::vector<int64_t>> feet;
  double contact_height_cm = 5.0; // target foot within this height of its ground -> contact
  double contact_speed_cm_s = 50.0;
  // Consecutive queries closer than this (seconds) are left out of the
  // velocity term: their difference quotient is mostly float rounding.
  double velocity_min_dt_s = 1.0 / 240.0;
};

// Per skeleton of a dataset: the mean size over its topologies divided by
// this skeleton's topology's size, where a skeleton's size is its longest
// chain of bones from the root (cm, the first skeleton of each topology).
// A chicken's centimetre then counts as much of its body as a human's does.
// Empty when the skeletons share one topology (every scale would be 1).
std::vector<double> skeleton_position_scales(const std::vector<motion::Skeleton>& skeletons);

// Joints that were not decoded keep their ground-truth rotation in the FK of
// the prediction, so L_FK measures only the decoded joints' effect.
LossTerms funphase_loss(const LossInputs& in, const LossWeights& weights = {});

// Phase consistency of two encodings of one clip, window b starting
// `moved` ([B], in window lengths) after window a. With the latent axis read
// as the window's time (τ = 2π t / W for a window of W seconds), a channel
// a·sin(2π(f·τ − s)) + b turns 2π·f times per window (2π f / W Hz), and the
// same motion seen a share x of a window later has its shift at s − 2π f x.
// Per channel the mismatch m = s_b − s_a + 2π f̄ x (f̄ the two windows' mean)
// costs 1 − cos 2πm (0 when the phase advanced as the frequency says, 2 at
// half a turn off), weighted by the channel's share of a_a·a_b in its window
// (held constant, so shrinking an amplitude does not escape it). Returns the
// mean over windows: a scalar in [0, 2].
torch::Tensor phase_consistency_loss(const nn::PhaseParams& a, const nn::PhaseParams& b, const torch::Tensor& moved);

}  // namespace funphase::train
