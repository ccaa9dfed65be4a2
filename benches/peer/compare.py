"""Peer comparison: pyFBS's LM-FBS recipe on the arrays rcsa couples.

Loads the component receptances written by `cargo run --release --example peer_export`, couples
them with the LM-FBS formula from pyFBS's documentation (block-diagonal Y_AnB, signed Boolean
B, Y_ABn = Y_AnB - Y_AnB B^T (B Y_AnB B^T + Gamma)^-1 B Y_AnB, with Gamma the joint compliance
added for flexible joints), checks it against rcsa's result and prints the time ratio of one run.
"""
import pathlib
import sys
import time

import numpy as np

try:
    # pyFBS (distribution `pyFBS`, module `pyfbs` since 1.0) ships no LM-FBS function: its
    # documentation couples with plain numpy, as below. Importing it records the version.
    import importlib.metadata

    import pyfbs  # noqa: F401 - imported to show it loads

    # The distribution's version: pyFBS 1.0.7's module still says `__version__ = "1.0.0"`.
    PYFBS = importlib.metadata.version("pyFBS")
except Exception as exc:  # pragma: no cover - informative only
    PYFBS = f"not importable ({exc.__class__.__name__})"

d = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "target/peer")
Y_A, Y_B = np.load(d / "y_a.npy"), np.load(d / "y_b.npy")
B = np.load(d / "b.npy")[0].real
gamma = np.load(d / "joint_compliance.npy")
Y_rcsa = np.load(d / "y_rcsa.npy")
t_rcsa = float((d / "rcsa_time.txt").read_text().split()[0])

t0 = time.perf_counter()
na, nb = Y_A.shape[1], Y_B.shape[1]
Y_AnB = np.zeros((Y_A.shape[0], na + nb, na + nb), dtype=complex)
Y_AnB[:, :na, :na] = Y_A
Y_AnB[:, na:, na:] = Y_B
Bu = Bf = B
interface = Bu @ Y_AnB @ Bf.T + gamma[:, None, None] * np.eye(B.shape[0])[None]
Y_ABn = Y_AnB - Y_AnB @ Bf.T @ np.linalg.pinv(interface) @ Bu @ Y_AnB
t_peer = time.perf_counter() - t0

# The same formula with an LU solve instead of the pseudo-inverse, as an accuracy reference.
t1 = time.perf_counter()
Y_solve = Y_AnB - Y_AnB @ Bf.T @ np.linalg.solve(interface, Bu @ Y_AnB)
t_solve = time.perf_counter() - t1

scale = np.abs(Y_solve).max(axis=(1, 2))
def rel(x):
    return (np.abs(x - Y_solve).max(axis=(1, 2)) / scale).max()
err_rcsa, err_pinv = rel(Y_rcsa), rel(Y_ABn)
print(f"pyFBS: {PYFBS}; numpy {np.__version__}")
print(f"lines {Y_A.shape[0]}, DOFs {na}+{nb}, constraints {B.shape[0]}, max cond(Z) {np.linalg.cond(interface).max():.1e}")
print(f"max relative difference to numpy LU-solve LM-FBS: rcsa {err_rcsa:.2e}, pinv recipe {err_pinv:.2e}")
print(f"time: rcsa {t_rcsa:.4f} s, LM-FBS recipe (pinv) {t_peer:.4f} s = {t_peer / t_rcsa:.1f}x, "
      f"LM-FBS with solve {t_solve:.4f} s = {t_solve / t_rcsa:.1f}x")
sys.exit(0 if err_rcsa < 1e-9 else 1)
