"""Fit nfoursid (PyPI ``nfoursid``) on output-only series, for ``bench_models.py`` part (a).

Needs only numpy, pandas and nfoursid, so it runs in a separate environment that has nfoursid (the
project's own environment does not install it):

    python scripts/nfoursid_runner.py IN.npz OUT.npz

``IN.npz``: ``y`` (n_systems, n_samples, n_outputs), ``block_rows`` (int array), ``order``, ``n_time``
(systems timed), ``reps`` (fits per timed system, the best kept). ``OUT.npz``: ``eigenvalues``
(n_block_rows, n_systems, order) complex, ``seconds`` (n_block_rows, n_systems; NaN for the untimed
systems), ``version``.
"""

from __future__ import annotations

import sys
import time

import numpy as np


def fit_eigenvalues(y: np.ndarray, block_rows: int, order: int) -> np.ndarray:
    """Eigenvalues of nfoursid's ``A`` for one output series y of shape (n_samples, n_outputs)."""
    import pandas as pd
    from nfoursid.nfoursid import NFourSID

    cols = [f"y{k}" for k in range(y.shape[1])]
    model = NFourSID(pd.DataFrame(y, columns=cols), output_columns=cols, num_block_rows=int(block_rows))
    model.subspace_identification()
    ss, _ = model.system_identification(rank=int(order))
    return np.linalg.eigvals(ss.a)


def run(inp: dict) -> dict:
    """Fit every system at every block-row count; time the first ``n_time`` (best of ``reps``)."""
    from importlib.metadata import version

    ys, brs = np.asarray(inp["y"]), [int(b) for b in inp["block_rows"]]
    order, n_time, reps = int(inp["order"]), int(inp["n_time"]), int(inp["reps"])
    eig = np.empty((len(brs), ys.shape[0], order), dtype=complex)
    sec = np.full((len(brs), ys.shape[0]), np.nan)
    for b, br in enumerate(brs):
        for k, y in enumerate(ys):
            times = []
            for _ in range(reps if k < n_time else 1):
                t0 = time.perf_counter()
                eig[b, k] = fit_eigenvalues(y, br, order)
                times.append(time.perf_counter() - t0)
            if k < n_time:
                sec[b, k] = min(times)
    return {"eigenvalues": eig, "seconds": sec,
            "version": np.array(version("nfoursid"))}


def main() -> None:
    src, dst = sys.argv[1:3]
    with np.load(src) as f:
        out = run(dict(f))
    np.savez(dst, **out)


if __name__ == "__main__":
    main()
