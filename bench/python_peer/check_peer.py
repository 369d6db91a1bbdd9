#!/usr/bin/env python3
"""Cross-implementation check: the Python peer (funphase_peer.py), given the
C++ model's weights and inputs from a fixture written by tests/peer/peer_fixture,
must reproduce the C++ encoding, decoding, training loss and every parameter's
gradient to float tolerance.

    check_peer.py FIXTURE.safetensors

Exit status: 0 equal, 1 different (each mismatch printed), 77 skipped (no
torch in this Python: ctest reports the test as skipped, never failed).
"""
import json
import os
import sys

try:
    import torch
except ImportError:
    print("check_peer: skipped: this Python (%s) has no torch; on Debian: apt install python3-torch" % sys.executable)
    sys.exit(77)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import funphase_peer as peer  # noqa: E402

# The fixture is float64: two implementations of the same function agree to
# rounding (~1e-13 here); a wrong operation anywhere is off by far more.
RTOL, ATOL = 1e-9, 1e-11


def main(path):
    torch.set_num_threads(1)
    t, meta = peer.load_safetensors(path)
    config = json.loads(meta["config"])
    loss_meta = json.loads(meta["loss"])
    model = peer.FunPhase(config).double()

    stored = {k[len("param."):]: v for k, v in t.items() if k.startswith("param.")}
    if "weights" in meta:  # a trained run's fixture: the weights are the run's own file
        weights, weights_meta = peer.load_safetensors(meta["weights"])
        if weights_meta.get("format") != "funphase-weights":
            print("check_peer: %s: not funphase weights" % meta["weights"])
            return 1
        if json.loads(weights_meta["model_config"]) != config:
            print("check_peer: %s: its model_config is not the fixture's" % meta["weights"])
            return 1
        stored = weights
    ours = dict(model.named_parameters())
    missing, extra = sorted(set(ours) - set(stored)), sorted(set(stored) - set(ours))
    if missing or extra:
        print("check_peer: parameter names differ: missing in C++ %s, extra in C++ %s" % (missing, extra))
        return 1
    with torch.no_grad():
        for name, p in ours.items():
            if p.shape != stored[name].shape:
                print("check_peer: %s: C++ shape %s, peer %s" % (name, list(stored[name].shape), list(p.shape)))
                return 1
            p.copy_(stored[name])

    failures = []
    also_read = ""
    try:  # huggingface's reader, where installed, must read the same tensors
        import safetensors
        from safetensors.torch import load_file
    except ImportError:
        pass
    else:
        theirs = load_file(path)
        if set(theirs) != set(t) or any(not torch.equal(theirs[k], t[k]) for k in t):
            failures.append("safetensors.torch.load_file reads other tensors than funphase_peer.load_safetensors")
        also_read = "; safetensors %s reads the file alike" % safetensors.__version__

    def same(name, ours_value, cpp_value):
        ours_value, cpp_value = ours_value.detach(), cpp_value.to(ours_value.dtype)
        if ours_value.shape != cpp_value.shape or not torch.allclose(ours_value, cpp_value, rtol=RTOL, atol=ATOL):
            diff = (ours_value - cpp_value).abs().max().item() if ours_value.shape == cpp_value.shape else "shape"
            failures.append("%s: max |peer - C++| = %s" % (name, diff))

    latent, params, decoder_latent = model.encode(t["in.rot6d"], t["in.root"], t["in.times"], t["in.joint_codes"],
                                                  t["in.joint_mask"])
    same("enc.latent", latent, t["enc.latent"])
    same("enc.decoder_latent", decoder_latent, t["enc.decoder_latent"])
    if params is not None:
        for key in ("shift", "amplitude", "frequency", "offset"):
            same("enc." + key, params[key], t["enc." + key])
    elif "enc.shift" in t:
        failures.append("the C++ model has a phase layer, the peer's config none")

    codes = t["in.joint_codes"]
    rot6d, root = model.decode(decoder_latent, t["off.times"], codes.index_select(1, t["off.joints"]))
    same("off.rot6d", rot6d, t["off.rot6d"])
    same("off.root", root, t["off.root"])

    qj = t["loss.query_joints"]
    pred_rot6d, pred_root = model.decode(decoder_latent, t["in.times"], codes.index_select(1, qj))
    terms = peer.funphase_loss(pred_rot6d, pred_root, t["in.rot6d"], t["in.root"], t["loss.target_positions"], qj,
                               t["in.times"], t["in.joint_mask"], t["loss.offsets"], t["loss.root_mean"],
                               t["loss.root_std"], loss_meta["parents"], loss_meta["feet"], loss_meta["weights"],
                               loss_meta["contact_height_cm"], loss_meta["contact_speed_cm_s"],
                               loss_meta["velocity_min_dt_s"])
    for key in ("rotation", "root", "fk", "foot", "velocity", "total"):
        same("loss." + key, terms[key], t["loss." + key])
    terms["total"].backward()
    for name, p in ours.items():
        same("grad." + name, p.grad, t["grad." + name])

    count = sum(p.numel() for p in ours.values())
    if failures:
        print("check_peer: %s: %d of the values differ:" % (path, len(failures)))
        for f in failures:
            print("  " + f)
        return 1
    print("check_peer: %s: %d parameters; encoding, decoding, loss %.6f and %d gradients equal (torch %s%s)"
          % (os.path.basename(path), count, terms["total"].item(), len(ours), torch.__version__, also_read))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
