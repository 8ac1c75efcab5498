#!/usr/bin/env python3
"""Parity fixture and speed reference for `crates/lerobot` against LeRobot's own VQ-BeT.

LeRobot pinned: lerobot==0.4.4 (Python 3.11, torch from PyPI), in a virtualenv outside the repository (its folder in $VENV):

    python3.11 -m venv "$VENV" && "$VENV"/bin/pip install lerobot==0.4.4

Steps (from the repository root):

    # 1. a seeded random checkpoint folder in LeRobot 0.4's layout, written by the Rust side
    cargo run --release -p lerobot-vqbet --example random_checkpoint -- /tmp/lr-ckpt --seed 2024
    # 2. five Push-T frames rendered by pusht-sim (gym-pusht's 96 x 96 `pixels`) and the agent positions
    cargo run --release -p pusht-sim --example lerobot_frames -- /tmp/lr-frames
    # 3. LeRobot builds its VQBeTPolicy from config.json, loads the weights with strict=True (every name
    #    and shape must match LeRobot's modules), writes its own processor files into the folder, and
    #    records the intermediate outputs on the frames
    "$VENV"/bin/python scripts/lerobot_parity.py record --ckpt /tmp/lr-ckpt --frames /tmp/lr-frames \
        --out crates/lerobot/tests/data
    # 4. speed of LeRobot's CPU forward of the same weights (torch threads = 2)
    "$VENV"/bin/python scripts/lerobot_parity.py bench --ckpt /tmp/lr-ckpt --frames /tmp/lr-frames

`record` writes into --out: `expected.safetensors` (the recorded outputs), the frames and states it
used, the processor files LeRobot wrote, and `provenance.json`. The fixed codes of the recorded
chunks are drawn by `torch.multinomial`, replaced for the call by a function returning them.
"""

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import torch
from PIL import Image
from safetensors.torch import load_file, save_file

import lerobot
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.vqbet.modeling_vqbet import VQBeTPolicy
from lerobot.policies.vqbet.processor_vqbet import make_vqbet_pre_post_processors

FIXED_CODES = [[3, 11], [0, 15], [7, 7]]


def load_policy(ckpt: Path):
    cfg = PreTrainedConfig.from_pretrained(ckpt)
    cfg.device = "cpu"
    policy = VQBeTPolicy(cfg)
    state = load_file(ckpt / "model.safetensors")
    missing, unexpected = policy.load_state_dict(state, strict=True)
    assert not missing and not unexpected
    policy.eval()
    stats = {}
    for name in ["policy_preprocessor_step_3_normalizer_processor.safetensors"]:
        for k, v in load_file(ckpt / name).items():
            key, stat = k.rsplit(".", 1)
            stats.setdefault(key, {})[stat] = v
    pre, post = make_vqbet_pre_post_processors(cfg, dataset_stats=stats)
    return cfg, policy, pre, post


def load_frames(frames: Path):
    imgs = [np.asarray(Image.open(frames / f"frame{t}.png").convert("RGB")) for t in range(5)]
    states = json.loads((frames / "states.json").read_text())
    return imgs, np.asarray(states["agent_pos"], dtype=np.float32), states


def batch_of(cfg, pre, imgs, agent):
    """The normalised window: image (1, 5, 1, 3, H, W) in [0, 1] and state (1, 5, 2), as LeRobot's
    env wrapper (`preprocess_observation`) and the preprocessor make them."""
    frames, states = [], []
    key = next(iter(cfg.image_features))
    for img, pos in zip(imgs, agent):
        obs = {
            key: torch.from_numpy(img).permute(2, 0, 1).float().div(255.0),
            "observation.state": torch.from_numpy(pos),
        }
        obs = pre(obs)
        frames.append(obs[key])
        states.append(obs["observation.state"])
    return {
        "observation.images": torch.stack(frames, dim=1).unsqueeze(2),
        "observation.state": torch.stack(states, dim=1),
    }


def record(args):
    cfg, policy, pre, post = load_policy(args.ckpt)
    imgs, agent, states_json = load_frames(args.frames)
    batch = batch_of(cfg, pre, imgs, agent)
    model = policy.vqbet
    rec = {}
    hooks = [
        model.rgb_encoder.backbone.register_forward_hook(lambda m, i, o: rec.__setitem__("backbone", o)),
        model.rgb_encoder.pool.register_forward_hook(lambda m, i, o: rec.__setitem__("keypoints", o)),
        model.rgb_encoder.register_forward_hook(lambda m, i, o: rec.__setitem__("feature", o)),
        model.policy.register_forward_hook(lambda m, i, o: rec.__setitem__("gpt", o)),
        model.action_head.register_forward_hook(lambda m, i, o: rec.__setitem__("head", o)),
    ]
    out = {}
    real_multinomial = torch.multinomial
    for ci, codes in enumerate(FIXED_CODES):
        def fixed(probs, num_samples, *a, **k):
            rows = probs.shape[0] // 2
            return torch.tensor(codes * rows, dtype=torch.long).view(-1, 1)
        torch.multinomial = fixed
        try:
            with torch.no_grad():
                chunk = model(batch, rollout=True)[:, : cfg.action_chunk_size]
        finally:
            torch.multinomial = real_multinomial
        action = post(chunk)
        out[f"action_{ci}"] = action[0].contiguous()
        out[f"decoded_{ci}"] = rec["head"]["decoded_action"].contiguous()
        out[f"predicted_{ci}"] = rec["head"]["predicted_action"][0].contiguous()
    for h in hooks:
        h.remove()
    # Channels last, as the Rust side keeps feature maps.
    out["backbone"] = rec["backbone"].permute(0, 2, 3, 1).contiguous()
    out["keypoints"] = rec["keypoints"].contiguous()
    out["feature"] = rec["feature"].contiguous()
    out["gpt"] = rec["gpt"][0].contiguous()
    out["logits"] = rec["head"]["cbet_logits"].contiguous()
    out["codes"] = torch.tensor(FIXED_CODES, dtype=torch.int64)
    dst = args.out
    dst.mkdir(parents=True, exist_ok=True)
    save_file({k: v.float() if v.is_floating_point() else v for k, v in out.items()}, dst / "expected.safetensors")
    for t in range(5):
        shutil.copy(args.frames / f"frame{t}.png", dst / f"frame{t}.png")
    (dst / "states.json").write_text(json.dumps(states_json, indent=2) + "\n")
    # LeRobot's own processor files and config, for the loader's layout test.
    proc = dst / "processors"
    proc.mkdir(exist_ok=True)
    pre.save_pretrained(proc)
    post.save_pretrained(proc)
    cfg.save_pretrained(proc)
    provenance = {
        "script": "scripts/lerobot_parity.py record",
        "lerobot": lerobot.__version__ if hasattr(lerobot, "__version__") else "0.4.4",
        "torch": torch.__version__,
        "python": sys.version.split()[0],
        "checkpoint": "random weights from `cargo run --release -p lerobot-vqbet --example random_checkpoint -- DIR --seed 2024` (full Push-T size, 2024-era architecture: GroupNorm, 3 action-query tokens)",
        "frames": "`cargo run --release -p pusht-sim --example lerobot_frames -- DIR` (seed %d)" % states_json["seed"],
        "fixed_codes": FIXED_CODES,
        "outputs": {k: list(v.shape) for k, v in out.items()},
    }
    (dst / "provenance.json").write_text(json.dumps(provenance, indent=2) + "\n")
    print(json.dumps(provenance["outputs"]))


def bench(args):
    torch.set_num_threads(args.threads)
    cfg, policy, pre, post = load_policy(args.ckpt)
    imgs, agent, _ = load_frames(args.frames)
    batch = batch_of(cfg, pre, imgs, agent)
    model = policy.vqbet
    results = {"torch": torch.__version__, "threads": torch.get_num_threads()}

    def timeit(name, fn, reps):
        with torch.no_grad():
            for _ in range(3):
                fn()
            ts = []
            for _ in range(reps):
                t0 = time.perf_counter()
                fn()
                ts.append((time.perf_counter() - t0) * 1e3)
        ts.sort()
        results[name] = {"median_ms": ts[len(ts) // 2], "min_ms": ts[0], "reps": reps}
        print(f"{name}: median {ts[len(ts) // 2]:.2f} ms, min {ts[0]:.2f} ms ({reps} calls)", flush=True)

    n = args.samples
    rep = {k: v.repeat(n, *([1] * (v.dim() - 1))) for k, v in batch.items()}
    one = {k: v[:, -1:] for k, v in batch.items()}
    # LeRobot / bid_lerobot: N samples = the window repeated N times through the whole model.
    timeit(f"lerobot forward, batch {n} (N = {n} as bid_lerobot draws them)", lambda: model(rep, rollout=True), args.reps)
    # The cheapest PyTorch decision: one window through the model (one sample).
    timeit("lerobot forward, batch 1 (one window, 5 frames through the backbone)", lambda: model(batch, rollout=True), args.reps)
    # What a decision with a frame cache needs: one frame through the encoder.
    timeit("lerobot rgb encoder, one frame", lambda: model.rgb_encoder(one["observation.images"][:, 0, 0]), args.reps)
    print(json.dumps(results, indent=2))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record")
    r.add_argument("--ckpt", type=Path, required=True)
    r.add_argument("--frames", type=Path, required=True)
    r.add_argument("--out", type=Path, required=True)
    b = sub.add_parser("bench")
    b.add_argument("--ckpt", type=Path, required=True)
    b.add_argument("--frames", type=Path, required=True)
    b.add_argument("--threads", type=int, default=2)
    b.add_argument("--samples", type=int, default=20)
    b.add_argument("--reps", type=int, default=20)
    args = p.parse_args()
    torch.manual_seed(0)
    record(args) if args.cmd == "record" else bench(args)


if __name__ == "__main__":
    main()
