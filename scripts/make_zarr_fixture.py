#!/usr/bin/env python3
"""Write the small Push-T zarr fixture read by `crates/pusht-sim/tests/dataset_fixture.rs`.

The file is written the way diffusion_policy's `ReplayBuffer.add_episode(..., compressors='disk')` writes
`pusht_cchi_v7_replay.zarr` (see docs/reference/gym-pusht.md §10), re-implemented here from its
documented behaviour so the script needs only `zarr<3`, numcodecs and numpy:

* zarr v2 groups `data/` and `meta/`, arrays created with `zeros` (fill value 0) and grown one episode at
  a time with `resize` + slice assignment;
* `data/*`: float32, `Blosc(cname='zstd', clevel=5, shuffle=BITSHUFFLE)`, time-only chunks whose length is
  the first episode's length (diffusion_policy's `get_optimal_chunks` for rows far below its 2 MB target);
* `meta/episode_ends`: int64, uncompressed, re-chunked to `int(1.5 * n)` whenever it outgrows its chunk.

Values come from a formula that the Rust test recomputes bit for bit (no rounding anywhere):

    h(g, c) = ((131 * g + 1031 * c + 7) * 2654435761) mod 2**24     g: global step, c: column id
    u(g, c) = h(g, c) / 2**24                                        in [0, 1), 24 significant bits
    state[g, c]         = 512 * u(g, c)           for c in 0..4 (agent xy, block xy, px)
    state[g, 4]         = 16 * u(g, 4) - 8        raw block angle, deliberately outside [0, 2 pi)
    action[g, j]        = 512 * u(g, 5 + j)       j in 0..2
    keypoint[g, k, j]   = 512 * u(g, 7 + 2k + j)  k in 0..9, j in 0..2
    n_contacts[g, 0]    = h(g, 25) mod 4

Episode lengths are 40, 37, 45 (122 steps): chunks of 40 steps, so chunk boundaries do not fall on episode
boundaries and the last chunk is partial.

Usage (from the repository root):
    python3 -m venv .venv-zarr && .venv-zarr/bin/pip install "zarr<3" numcodecs numpy
    PYTHON=.venv-zarr/bin/python    # or python3, or any environment with zarr<3
    $PYTHON scripts/make_zarr_fixture.py crates/pusht-sim/tests/fixtures/pusht_fixture.zarr
"""

import math
import shutil
import sys
from pathlib import Path

import numcodecs
import numpy as np
import zarr

EPISODE_LENGTHS = [40, 37, 45]
TARGET_CHUNK_BYTES = 2e6  # diffusion_policy's get_optimal_chunks target


def u(g: int, c: int) -> float:
    h = ((131 * g + 1031 * c + 7) * 2654435761) % (1 << 24)
    return h / float(1 << 24)


def n_contacts_value(g: int) -> float:
    return float((((131 * g + 1031 * 25 + 7) * 2654435761) % (1 << 24)) % 4)


def episode_arrays(start: int, length: int) -> dict:
    steps = range(start, start + length)
    state = np.array(
        [[512.0 * u(g, c) for c in range(4)] + [16.0 * u(g, 4) - 8.0] for g in steps], dtype=np.float64
    )
    action = np.array([[512.0 * u(g, 5 + j) for j in range(2)] for g in steps], dtype=np.float64)
    keypoint = np.array(
        [[[512.0 * u(g, 7 + 2 * k + j) for j in range(2)] for k in range(9)] for g in steps], dtype=np.float64
    )
    n_contacts = np.array([[n_contacts_value(g)] for g in steps], dtype=np.float64)
    out = {"state": state, "action": action, "keypoint": keypoint, "n_contacts": n_contacts}
    # Every value has at most 24 significant bits, so the float32 cast is exact.
    for key, value in out.items():
        cast = value.astype(np.float32)
        assert np.array_equal(cast.astype(np.float64), value), key
        out[key] = cast
    return out


def time_chunks(shape: tuple, itemsize: int) -> tuple:
    """Time-only chunking: the whole first episode unless a chunk would exceed the 2 MB target."""
    row_bytes = itemsize * int(np.prod(shape[1:]))
    return (min(shape[0], math.ceil(TARGET_CHUNK_BYTES / row_bytes)),) + tuple(shape[1:])


def main() -> None:
    if len(sys.argv) != 2:
        sys.exit(f"usage: {sys.argv[0]} OUT.zarr")
    out = Path(sys.argv[1])
    if out.exists():
        shutil.rmtree(out)
    root = zarr.open_group(str(out), mode="w")
    data = root.require_group("data")
    meta = root.require_group("meta")
    episode_ends = meta.zeros("episode_ends", shape=(0,), dtype=np.int64, compressor=None)
    disk = numcodecs.Blosc(cname="zstd", clevel=5, shuffle=numcodecs.Blosc.BITSHUFFLE)

    n_steps = 0
    for length in EPISODE_LENGTHS:
        episode = episode_arrays(n_steps, length)
        new_len = n_steps + length
        for key, value in episode.items():
            if key not in data:
                arr = data.zeros(
                    key,
                    shape=(new_len,) + value.shape[1:],
                    chunks=time_chunks(value.shape, value.dtype.itemsize),
                    dtype=value.dtype,
                    compressor=disk,
                )
            else:
                arr = data[key]
                arr.resize((new_len,) + value.shape[1:])
            arr[n_steps:new_len] = value
        n_steps = new_len

        episode_ends.resize(episode_ends.shape[0] + 1)
        episode_ends[-1] = n_steps
        if episode_ends.chunks[0] < episode_ends.shape[0]:
            values = episode_ends[:]
            del meta["episode_ends"]
            episode_ends = meta.array(
                "episode_ends",
                values,
                chunks=(int(values.shape[0] * 1.5),),
                dtype=np.int64,
                compressor=None,
            )

    print(f"wrote {out}: {len(EPISODE_LENGTHS)} episodes, {n_steps} steps")
    print(root.tree())


if __name__ == "__main__":
    main()
