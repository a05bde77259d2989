"""The shipped DMA example, docs/cases/dma-sweep-raw.csv: what it is and how it was made (run to regenerate it).

A synthetic temperature–frequency sweep of a cover whose behaviour is stated exactly: the paper's
Prony series (E0 = 3.5166 GPa, g_i and τ_i of docs/model.md, "The system") taken as the cover at T_ref = 30 °C, with
the WLF shift of C1 = 8.86, C2 = 101.6 K (Williams, Landel and Ferry's constants, here referred to
30 °C). "Measured" like a DMA instrument sweeps: 10 temperatures 0 … 90 °C, 16 frequencies
0.1 … 100 Hz (5 per decade) at each, E′ and E″ in MPa with a seeded multiplicative scatter of
0.5 % (E′) and 2 % (E″), and the temperature drifting by up to ±0.1 °C within a set (the ``Set``
column groups the rows, each set at its mean temperature).

    .venv/bin/python docs/cases/dma_example.py          # rewrites docs/cases/dma-sweep-raw.csv
"""

from pathlib import Path

import numpy as np

from fenics_barring import config
from fenics_barring.material import wlf_log_shift
from fenics_barring.cover_data.prony import storage_loss

E0, T_REF, C1, C2 = 3.5166e9, 30.0, 8.86, 101.6
TEMPERATURES = np.arange(0.0, 91.0, 10.0)
FREQUENCIES = 10.0 ** np.linspace(-1.0, 2.0, 16)
SCATTER = (0.005, 0.02)
SEED = 20251218
OUT = Path(__file__).with_name("dma-sweep-raw.csv")


def sweep():
    """Rows (f Hz, E′ MPa, E″ MPa, T °C, set) of the synthetic sweep."""
    rng = np.random.default_rng(SEED)
    g, tau = np.array(config.PAPER_PRONY_WEIGHTS), np.array(config.PAPER_PRONY_TAU)
    rows = []
    for k, T in enumerate(TEMPERATURES):
        T_point = T + rng.uniform(-0.1, 0.1, FREQUENCIES.size)
        omega = 2 * np.pi * FREQUENCIES * 10.0 ** wlf_log_shift(T, T_REF, C1, C2)
        stor, loss = storage_loss(E0, g, tau, omega)
        stor *= 1 + SCATTER[0] * rng.standard_normal(stor.size)
        loss *= 1 + SCATTER[1] * rng.standard_normal(loss.size)
        rows += [(f, s / 1e6, lo / 1e6, t, k) for f, s, lo, t in zip(FREQUENCIES, stor, loss, T_point)]
    return rows


if __name__ == "__main__":
    lines = ["f,E_stor,E_loss,T,Set", "Hz,MPa,MPa,C,-"]
    lines += [f"{f:.6g},{s:.6g},{lo:.6g},{t:.3f},{k}" for f, s, lo, t, k in sweep()]
    OUT.write_text("\n".join(lines) + "\n")
    print(f"wrote {OUT} ({len(lines) - 2} points)")
