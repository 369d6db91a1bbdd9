"""The FunPhase autoencoder and its training loss in PyTorch eager: a peer of
funphase's C++ network (include/funphase/nn/funphase_model.h), parameter for
parameter, under the same parameter names, so a C++ model's weights load into
it as they are and both compute the same function.

Used by check_peer.py (equal outputs, loss and gradients to float tolerance)
and bench_peer.py (the same train step and batch-1 inference timed in
Python). Shapes follow the C++ headers: B windows, T frames, J joints, Q query
times, C channels, N latent samples.
"""
import json
import math
import struct

import torch
import torch.nn as nn
import torch.nn.functional as F

# --- the network ---------------------------------------------------------------


class FourierTimeEncoding:
    """sin/cos of 2π f_k t for K frequencies spaced geometrically in Hz, interleaved."""

    def __init__(self, frequencies, min_freq, max_freq):
        ratio = max_freq / min_freq
        self.freqs = torch.tensor(
            [min_freq * ratio ** (0.0 if frequencies == 1 else k / (frequencies - 1)) for k in range(frequencies)],
            dtype=torch.float64)

    def dim(self):
        return 2 * self.freqs.numel()

    def __call__(self, times):
        angle = times.unsqueeze(-1) * (2.0 * math.pi * self.freqs).to(times.dtype)
        return torch.stack((angle.sin(), angle.cos()), -1).flatten(-2)


class Attention(nn.Module):
    def __init__(self, dim, heads):
        super().__init__()
        self.heads = heads
        self.to_query = nn.Linear(dim, dim)
        self.to_key_value = nn.Linear(dim, 2 * dim)
        self.to_out = nn.Linear(dim, dim)

    def forward(self, query, context, key_mask=None):
        b, nq, d = query.shape
        nk = context.shape[1]
        hd = d // self.heads
        q = self.to_query(query).view(b, nq, self.heads, hd).transpose(1, 2)
        kv = self.to_key_value(context).view(b, nk, 2, self.heads, hd)
        k, v = kv.select(2, 0).transpose(1, 2), kv.select(2, 1).transpose(1, 2)
        scores = torch.matmul(q, k.transpose(-2, -1)) * (1.0 / math.sqrt(hd))
        if key_mask is not None:
            scores = scores.masked_fill(key_mask.logical_not().view(b, 1, 1, nk), float("-inf"))
        out = torch.matmul(torch.softmax(scores, -1), v).transpose(1, 2).reshape(b, nq, d)
        return self.to_out(out)


class Mlp(nn.Module):
    def __init__(self, inp, hidden, out):
        super().__init__()
        self.fc1 = nn.Linear(inp, hidden)
        self.fc2 = nn.Linear(hidden, out)

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(x)))


class TransformerBlock(nn.Module):
    def __init__(self, dim, heads, mlp_ratio, cross):
        super().__init__()
        self.cross = cross
        hidden = max(1, int(math.floor(mlp_ratio * dim + 0.5)))  # C++ llround for positive values
        self.norm_query = nn.LayerNorm(dim)
        if cross:
            self.norm_context = nn.LayerNorm(dim)
        self.attention = Attention(dim, heads)
        self.norm_mlp = nn.LayerNorm(dim)
        self.mlp = Mlp(dim, hidden, dim)

    def forward(self, x, context=None, key_mask=None):
        h = self.norm_query(x)
        if self.cross:
            h = x + self.attention(h, self.norm_context(context), key_mask)
        else:
            h = x + self.attention(h, h)
        return h + self.mlp(self.norm_mlp(h))


class PerceiverEncoder(nn.Module):
    def __init__(self, dim, latent_count, blocks, depth, heads, mlp_ratio):
        super().__init__()
        self.latents = nn.Parameter(torch.randn(latent_count, dim) * 0.01)
        layers = []
        for _ in range(blocks):
            layers.append(TransformerBlock(dim, heads, mlp_ratio, True))
            layers.extend(TransformerBlock(dim, heads, mlp_ratio, False) for _ in range(depth))
        self.layers = nn.ModuleList(layers)
        self.final_norm = nn.LayerNorm(dim)

    def forward(self, tokens, key_mask=None):
        x = self.latents.unsqueeze(0).expand(tokens.shape[0], -1, -1)
        for block in self.layers:
            x = block(x, tokens, key_mask) if block.cross else block(x)
        return self.final_norm(x)


class PerceiverDecoder(nn.Module):
    def __init__(self, dim, blocks, heads, mlp_ratio, out_dim):
        super().__init__()
        self.layers = nn.ModuleList(TransformerBlock(dim, heads, mlp_ratio, True) for _ in range(blocks))
        self.final_norm = nn.LayerNorm(dim)
        self.head = Mlp(dim, dim, out_dim)

    def forward(self, queries, latents):
        x = queries
        for block in self.layers:
            x = block(x, latents)
        return self.head(self.final_norm(x))


class PhaseLayer(nn.Module):
    """DeepPhase's FFT layer: per channel frequency, amplitude, offset from the
    spectrum and a shift from a learned 2-vector, rebuilt as a·sin(2π(f·τ − s)) + b."""

    def __init__(self, channels, latent_length):
        super().__init__()
        bound = math.sqrt(6.0 / (latent_length + 2))
        self.shift_weight = nn.Parameter(torch.empty(channels, 2, latent_length).uniform_(-bound, bound))
        self.shift_bias = nn.Parameter(torch.zeros(channels, 2))

    def forward(self, latent):
        n = latent.shape[-1]
        spectrum = torch.fft.rfft(latent, dim=-1)
        power = torch.view_as_real(spectrum[..., 1:]).pow(2).sum(-1)
        bins = torch.arange(1, spectrum.shape[-1], dtype=latent.dtype) * (1.0 / (2.0 * math.pi))
        total = power.sum(-1) + 1e-12
        frequency = (power * bins).sum(-1) / total
        amplitude = 2.0 * total.sqrt() / n
        offset = torch.real(spectrum[..., 0]) / n
        v = torch.einsum("bcn,cin->bci", latent, self.shift_weight) + self.shift_bias
        turns = torch.atan2(v[..., 1], v[..., 0]) * (1.0 / (2.0 * math.pi))
        shift = torch.where(turns >= 0.5, turns - 1.0, turns)
        return {"shift": shift, "amplitude": amplitude, "frequency": frequency, "offset": offset}

    @staticmethod
    def rebuild(p, latent_length):
        tau = torch.arange(latent_length, dtype=p["frequency"].dtype) * (2.0 * math.pi / latent_length)
        f, s = p["frequency"].unsqueeze(-1), p["shift"].unsqueeze(-1)
        a, b = p["amplitude"].unsqueeze(-1), p["offset"].unsqueeze(-1)
        return a * torch.sin(2.0 * math.pi * (f * tau - s)) + b


def circular_conv(conv, x):
    k = conv.kernel_size[0]
    if k == 1:
        return conv(x)
    left = (k - 1) // 2
    return conv(F.pad(x, (left, k - 1 - left), mode="circular"))


def root_velocity(root, times):
    if root.shape[1] < 2:
        return torch.zeros_like(root)
    dt = (times[:, 1:] - times[:, :-1]).clamp_min(1e-6).unsqueeze(-1)
    forward = (root[:, 1:] - root[:, :-1]) / dt
    return torch.cat((forward, forward[:, -1:]), 1)


def latent_at_times(latent, times, window_seconds):
    b, c, n = latent.shape
    position = times * (n / window_seconds)
    below = position.floor()
    weight = (position - below).unsqueeze(1)
    lo = below.long().remainder(n)
    hi = (lo + 1).remainder(n)
    q = times.shape[1]

    def gather(index):
        return latent.gather(2, index.unsqueeze(1).expand(b, c, q))

    return (gather(lo) * (1 - weight) + gather(hi) * weight).transpose(1, 2)


class FunPhase(nn.Module):
    """config: the dict of a funphase model config (configs/<preset>.json keys)."""

    def __init__(self, config):
        super().__init__()
        c = self.config = dict(config)
        self.time_encoding = FourierTimeEncoding(c["time_frequencies"], c["time_min_freq"], c["time_max_freq"])
        td = self.time_encoding.dim()
        for key, what in (("latent_time_queries", "encoder curves read at the axis times"),
                          ("latent_from_frames", "curves read from the frames by relative-time attention"),
                          ("equivariant_decoder", "a decoder over the latent's samples without time codes")):
            if c.get(key):
                raise ValueError(f"the peer does not implement {key} ({what})")
        tokens = c["joint_latents"] + c["root_latents"]
        ratio, heads, depth = c["mlp_ratio"], c["heads"], c.get("encoder_depth", 1)
        self.joint_embed = nn.Linear(6 + c["joint_code_dim"] + td, c["joint_dim"])
        self.root_embed = nn.Linear((6 if c.get("root_velocity_input") else 3) + td, c["root_dim"])
        self.joint_encoder = PerceiverEncoder(c["joint_dim"], c["joint_latents"], c["joint_encoder_blocks"], depth,
                                              heads, ratio)
        self.root_encoder = PerceiverEncoder(c["root_dim"], c["root_latents"], c["root_encoder_blocks"], depth, heads,
                                             ratio)
        self.joint_to_latent = nn.Linear(c["joint_dim"], c["latent_length"])
        self.root_to_latent = nn.Linear(c["root_dim"], c["latent_length"])
        self.bottleneck = nn.Conv1d(tokens, c["channels"], c["bottleneck_kernel"])
        self.unbottleneck = nn.Conv1d(c["channels"], tokens, c["bottleneck_kernel"])
        if c.get("use_phase", True):
            self.phase = PhaseLayer(c["channels"], c["latent_length"])
        self.latent_to_joint = nn.Linear(c["latent_length"], c["joint_dim"])
        self.latent_to_root = nn.Linear(c["latent_length"], c["root_dim"])
        at_time = c["channels"] if c.get("latent_at_query_time") else 0
        self.joint_query = Mlp(c["joint_code_dim"] + td + at_time, c["joint_dim"], c["joint_dim"])
        self.root_query = Mlp(td + at_time, c["root_dim"], c["root_dim"])
        self.joint_decoder = PerceiverDecoder(c["joint_dim"], c["joint_decoder_blocks"], heads, ratio, 6)
        self.root_decoder = PerceiverDecoder(c["root_dim"], c["root_decoder_blocks"], heads, ratio, 3)
        if c.get("root_trend"):
            self.root_trend = nn.Linear(c["root_dim"], 3)
        for m in self.modules():
            if isinstance(m, (nn.Linear, nn.Conv1d)):
                nn.init.xavier_uniform_(m.weight)
                nn.init.zeros_(m.bias)

    def encode(self, rot6d, root, times, joint_codes, joint_mask=None):
        c = self.config
        b, t, j, _ = rot6d.shape
        time_code = self.time_encoding(times)
        features = torch.cat((rot6d, joint_codes.unsqueeze(1).expand(b, t, j, -1),
                              time_code.unsqueeze(2).expand(b, t, j, -1)), -1)
        tokens = self.joint_embed(features).reshape(b, t * j, c["joint_dim"])
        key_mask = None
        if joint_mask is not None:
            key_mask = joint_mask.bool().unsqueeze(1).expand(b, t, j).reshape(b, t * j)
        joint_latents = self.joint_encoder(tokens, key_mask)
        if c.get("root_velocity_input"):
            root = torch.cat((root, root_velocity(root, times)), -1)
        root_latents = self.root_encoder(self.root_embed(torch.cat((root, time_code), -1)))
        stacked = torch.cat((self.joint_to_latent(joint_latents), self.root_to_latent(root_latents)), 1)
        latent = circular_conv(self.bottleneck, stacked)
        if c.get("use_phase", True):
            params = self.phase(latent)
            return latent, params, PhaseLayer.rebuild(params, c["latent_length"])
        return latent, None, latent

    def decode(self, decoder_latent, times, joint_codes):
        c = self.config
        b, q, jq = decoder_latent.shape[0], times.shape[1], joint_codes.shape[1]
        tokens = circular_conv(self.unbottleneck, decoder_latent)
        joint_part, root_part = tokens.split((c["joint_latents"], c["root_latents"]), 1)
        joint_latents = self.latent_to_joint(joint_part)
        root_latents = self.latent_to_root(root_part)
        time_code = self.time_encoding(times)
        if c.get("latent_at_query_time"):
            time_code = torch.cat((time_code, latent_at_times(decoder_latent, times, c["window_seconds"])), -1)
        features = torch.cat((joint_codes.unsqueeze(1).expand(b, q, jq, -1),
                              time_code.unsqueeze(2).expand(b, q, jq, -1)), -1).reshape(b, q * jq, -1)
        rot6d = self.joint_decoder(self.joint_query(features), joint_latents).view(b, q, jq, 6)
        root = self.root_decoder(self.root_query(time_code), root_latents)
        if c.get("root_trend"):
            velocity = self.root_trend(root_latents.mean(1))
            root = root + (times / c["window_seconds"] - 0.5).unsqueeze(-1) * velocity.unsqueeze(1)
        return rot6d, root


# --- the training loss (include/funphase/train/losses.h) -------------------------


def sixd_to_matrix(sixd):
    eps = 1e-12 if sixd.dtype == torch.float64 else 1e-8
    a1, a2 = sixd[..., 0:3], sixd[..., 3:6]
    b1 = a1 / a1.norm(2, -1, True).clamp_min(eps)
    u2 = a2 - (b1 * a2).sum(-1, keepdim=True) * b1
    b2 = u2 / u2.norm(2, -1, True).clamp_min(eps)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack((b1, b2, b3), -1)


def safe_sqrt(squared):
    positive = squared > 0
    return torch.where(positive, torch.sqrt(torch.where(positive, squared, torch.ones_like(squared))),
                       torch.zeros_like(squared))


def geodesic_angle(a, b):
    m = torch.matmul(a.transpose(-1, -2), b)
    sx = m[..., 2, 1] - m[..., 1, 2]
    sy = m[..., 0, 2] - m[..., 2, 0]
    sz = m[..., 1, 0] - m[..., 0, 1]
    sin_angle = 0.5 * safe_sqrt(sx * sx + sy * sy + sz * sz)
    cos_angle = 0.5 * (m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2] - 1)
    return torch.atan2(sin_angle, cos_angle)


def forward_kinematics(local, root, offsets, parents):
    """local [...,J,3,3], root [...,3], offsets [...,J,3] -> positions [...,J,3]."""
    columns = offsets.unsqueeze(-1)
    rotations, positions = [local[..., 0, :, :]], [root.expand(local.shape[:-3] + (3,))]
    for j in range(1, len(parents)):
        p = parents[j]
        positions.append(positions[p] + torch.matmul(rotations[p], columns[..., j, :, :]).squeeze(-1))
        rotations.append(torch.matmul(rotations[p], local[..., j, :, :]))
    return torch.stack(positions, -2)


def masked_mean(value, mask):
    m = mask.to(value.dtype).expand_as(value)
    return (value * m).sum() / m.sum().clamp_min(1.0)


def funphase_loss(pred_rot6d, pred_root, target_rot6d, target_root, target_positions, query_joints, query_times,
                  joint_mask, offsets, root_mean, root_std, parents, feet, weights, contact_height_cm=5.0,
                  contact_speed_cm_s=50.0, velocity_min_dt_s=1.0 / 240.0):
    """One skeleton per batch (parents, feet: lists). Returns a dict of the terms."""
    cm_to_m = 0.01
    pred_m = sixd_to_matrix(pred_rot6d)
    target_m = sixd_to_matrix(target_rot6d)
    query_mask = joint_mask.index_select(1, query_joints).unsqueeze(1)
    rotation = masked_mean(geodesic_angle(pred_m, target_m.index_select(2, query_joints)), query_mask)
    root = F.mse_loss(pred_root, target_root)
    full_m = target_m.index_copy(2, query_joints, pred_m)
    pred_pos = forward_kinematics(full_m, pred_root * root_std + root_mean, offsets.unsqueeze(1), parents)
    jmask = joint_mask.unsqueeze(1).unsqueeze(-1)
    diff_m = (pred_pos - target_positions) * cm_to_m
    fk = masked_mean(diff_m.pow(2), jmask)
    q = query_times.shape[1]
    zero = torch.zeros((), dtype=pred_root.dtype)
    foot = zero
    if feet and q >= 2:
        idx = torch.tensor(feet, dtype=torch.long)
        pf, tf = pred_pos.index_select(2, idx), target_positions.index_select(2, idx)
        dt = (query_times[:, 1:] - query_times[:, :-1]).clamp_min(1e-4).unsqueeze(-1)
        ground = tf[..., 1].reshape(tf.shape[0], -1).min(1)[0]
        height = tf[..., 1] - ground.view(-1, 1, 1)
        t_vel = (tf[:, 1:] - tf[:, :-1]).norm(2, -1) / dt
        contact = (height[:, 1:] < contact_height_cm) & (height[:, :-1] < contact_height_cm) & (
            t_vel < contact_speed_cm_s)
        step = pf[:, 1:] - pf[:, :-1]
        hvel = torch.stack((step[..., 0], step[..., 2]), -1).norm(2, -1) / dt * cm_to_m
        slide = (hvel.pow(2) * contact.to(hvel.dtype)).sum() / contact.sum().to(hvel.dtype).clamp_min(1.0)
        depth = ((ground.view(-1, 1, 1) - pf[..., 1]).clamp_min(0.0) * cm_to_m).pow(2).mean()
        foot = slide + depth
    velocity = zero
    if q >= 2:
        dt = query_times[:, 1:] - query_times[:, :-1]
        pair = (dt >= velocity_min_dt_s).unsqueeze(-1).unsqueeze(-1) & jmask
        rate = (diff_m[:, 1:] - diff_m[:, :-1]) / dt.clamp_min(velocity_min_dt_s).unsqueeze(-1).unsqueeze(-1)
        velocity = masked_mean(rate.pow(2), pair)
    w = weights
    total = w["rotation"] * rotation + w["root"] * root + w["fk"] * fk + w["foot"] * foot
    if w.get("velocity", 0) > 0:
        total = total + w["velocity"] * velocity
    return {"total": total, "rotation": rotation, "root": root, "fk": fk, "foot": foot, "velocity": velocity,
            "pred_positions": pred_pos}


# --- safetensors ---------------------------------------------------------------

_DTYPES = {"F64": torch.float64, "F32": torch.float32, "F16": torch.float16, "BF16": torch.bfloat16,
           "I64": torch.int64, "I32": torch.int32, "I16": torch.int16, "I8": torch.int8, "U8": torch.uint8,
           "BOOL": torch.bool}


def load_safetensors(path):
    """(tensors by name, metadata) of a safetensors file, read here so the peer
    needs no package beyond torch (safetensors.torch.load_file reads it too)."""
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    metadata = header.pop("__metadata__", {})
    body = memoryview(data)[8 + n:]
    tensors = {}
    for name, e in header.items():
        begin, end = e["data_offsets"]
        dtype = _DTYPES[e["dtype"]]
        raw = bytearray(body[begin:end])
        t = torch.frombuffer(raw, dtype=dtype) if end > begin else torch.empty(0, dtype=dtype)
        tensors[name] = t.reshape(e["shape"]).clone()
    return tensors, metadata
