"""Which speeds the explicit model runs: every band scanned, whatever the predictor says.

A band N is scanned when its explicit resonance speed ω_N = 2π f_n / N (f_n the explicit nipped
frequency, Hz, from the run at the case's own speed) lies within the assessed range widened by
:data:`RANGE_MARGIN` either side: ω_N ± ``halfwidth`` rad/s at ``step`` rad/s (at most
:data:`MAX_STEP`). Every predicted window (:func:`fenics_barring.assessment.rules.predicted_windows`)
is scanned too, at the same step, widened by the predictor's calibrated error :data:`PREDICTOR_OFFSET`;
the case's own speed and the range's ends are always run. Speeds closer than :data:`MERGE` rad/s are one.

With a mating roll on its own support the kicked roll rings in the pair's two coupled vertical modes, each
with its own explicit frequency: :func:`mode_bands` scans the bands of every mode (ω_N = 2π f/N for each f),
each band tagged with its mode; a speed belongs to the band (of either mode) whose ω_N is nearest.

With both rolls covered each cover's memory returns to the nip after its own roll's revolution:
:func:`cover_bands` scans the upper cover's bands N ω = 2π f and the mating cover's M ω_l = 2π f
(ω_l the mating roll's angular speed), each band tagged with the roll whose cover it belongs to and
named by it (:func:`band_name`).

:func:`deciding_speeds` names, per band, where the finer mesh must check: the largest explicit σ and the
σ nearest zero.
"""

from __future__ import annotations

import math

import numpy as np

#: bands whose ω_N lies within the range ± this fraction are scanned
RANGE_MARGIN = 0.03
#: the scan's default step and half-width around ω_N (rad/s)
STEP = 0.5
HALFWIDTH = 3.0
#: the largest step of a scan (rad/s)
MAX_STEP = 0.5
#: the predictor's windows are widened by this (rad/s) either side: its measured speed offset from the explicit
#: windows on the round coarse mesh (docs/predictor.md, "The predictor's error, measured"). The predictor's nip
#: is small-strain; the explicit model's Green–Lagrange nip is softer, so every explicit frequency is lower:
#: f_pred/f_expl − 1 = 0.64 % (paper cover), 0.78 % (over-viscous), 1.18 % (elastic; 0.15 % with linear strain),
#: and a resonance, with its window, sits lower by ω (f_pred/f_expl − 1): the over-viscous window's lower edge
#: 146.03 predicted against 144.95 rad/s explicit (1.08 rad/s). The largest ratio, 1.18 %, at the highest
#: speed of a band near the core (≤ 170 rad/s for N ≥ 8) gives 2.0 rad/s. The rate's own error, ≤ 0.4 1/s at
#: the frequency-corrected speed, moves the steep lower edge by < 0.1 rad/s and makes the upper edge too wide,
#: not too narrow (predicted 151.9 against explicit 149.4 rad/s): it adds nothing. With the rate forms
#: (``solver.kinematics`` jaumann, green-naghdi) the explicit nip is the stiffer one (the paper cover at 209.8
#: against the predictor's 207.6 Hz, −1.04 %): the same width covers that offset, below instead of above.
PREDICTOR_OFFSET = 2.0
#: speeds closer than this (rad/s) are one explicit speed
MERGE = 0.2


def resonance_speed(f_n: float, N: int) -> float:
    """ω_N = 2π f_n / N (rad/s): the speed at which N f_r equals f_n (Hz)."""
    return 2 * math.pi * f_n / N


def bands(f_n: float, lo: float, hi: float, halfwidth: float = HALFWIDTH) -> list[dict]:
    """The bands to scan: [{"N", "omega_N", "interval": [a, b]}] for every N with ω_N in [lo, hi] ± RANGE_MARGIN."""
    out = []
    for N in range(1, int(2 * math.pi * f_n / (lo * (1 - RANGE_MARGIN))) + 2):
        w = resonance_speed(f_n, N)
        if lo * (1 - RANGE_MARGIN) <= w <= hi * (1 + RANGE_MARGIN):
            out.append({"N": N, "omega_N": w, "interval": [w - halfwidth, w + halfwidth]})
    return sorted(out, key=lambda b: b["omega_N"])


def mode_bands(modes: list[dict], lo: float, hi: float, halfwidth: float = HALFWIDTH) -> list[dict]:
    """:func:`bands` of every mode in ``modes`` ([{"name", "f" (Hz), ...}]: one for a fixed mating roll, the pair's
    two coupled modes on a sprung one), each band tagged with its mode's ``name`` as "mode", sorted by ω_N."""
    out = [{**b, "mode": m["name"]} for m in modes for b in bands(m["f"], lo, hi, halfwidth)]
    return sorted(out, key=lambda b: b["omega_N"])


def cover_bands(modes: list[dict], speed_ratio: float, lo: float, hi: float,
                halfwidth: float = HALFWIDTH) -> list[dict]:
    """The bands of two covered rolls: :func:`mode_bands`, the upper cover's memory (N ω = 2π f), tagged
    ``"memory": "upper"``, and the mating cover's (M ω_l = 2π f, ω_l = ``speed_ratio`` ω: ω_M = 2π f/(M q),
    q = s_r R_u/R_l, the mating roll's angular speed over the upper roll's), tagged ``"memory": "mating"`` with
    its M as "N", for every mode f of ``modes``; sorted by ω_N."""
    upper = [{**b, "memory": "upper"} for b in mode_bands(modes, lo, hi, halfwidth)]
    mating = [{**b, "memory": "mating", "omega_N": b["omega_N"] / speed_ratio,
               "interval": [b["omega_N"] / speed_ratio - halfwidth, b["omega_N"] / speed_ratio + halfwidth]}
              for b in mode_bands(modes, lo * speed_ratio, hi * speed_ratio, halfwidth)]
    return sorted(upper + mating, key=lambda b: b["omega_N"])


def band_key(b: dict) -> tuple:
    """What names a band (and the band a speed is classed in): its N, its mode and, for two covers, its memory."""
    return b["N"], b.get("mode"), b.get("memory")


#: the roll each memory of two covered rolls belongs to (:func:`cover_bands`)
ROLLS = {"upper": "the upper roll's cover", "mating": "the mating roll's cover"}


def band_name(b: dict) -> str:
    """"N = 9" of one cover; of two covered rolls the band with its family's number and its roll:
    "N = 9 of the upper roll's cover", "M = 17 of the mating roll's cover"."""
    if "memory" not in b:
        return f"N = {b['N']}"
    return f"{'M' if b['memory'] == 'mating' else 'N'} = {b['N']} of {ROLLS[b['memory']]}"


def grid(a: float, b: float, step: float) -> np.ndarray:
    """Speeds from a to b (rad/s) at most ``step`` apart, both ends included, on multiples of the step."""
    start, stop = math.floor(a / step) * step, math.ceil(b / step) * step
    return np.round(np.arange(start, stop + 0.5 * step, step), 6)


def speeds(band_list: list[dict], windows: list[dict], case_omega: float, lo: float, hi: float,
           step: float = STEP) -> list[dict]:
    """The explicit speeds: [{"omega", "N", "mode", "reason"}] sorted by ω (module docstring).

    ``N`` and ``mode`` are the band a speed belongs to: the scanned band whose ω_N is nearest (its "mode" if the
    bands carry one, :func:`mode_bands`; None without bands).
    """
    if not 0 < step <= MAX_STEP:
        raise ValueError(f"scan step {step:g} rad/s must be in (0, {MAX_STEP:g}]")
    picks = [(case_omega, "the case's own speed")]
    for b in band_list:
        of = f" of the {b['mode']} mode" if b.get("mode") not in (None, "core") else ""
        picks += [(float(w), f"scan of band {band_name(b)}{of} around ω_N = {b['omega_N']:.2f}")
                  for w in grid(*b["interval"], step)]
    for w in windows:
        picks += [(float(x), f"predicted window of N = {w['N']} ({w['lo']:.2f}–{w['hi']:.2f}) ± {PREDICTOR_OFFSET:g}")
                  for x in grid(w["lo"] - PREDICTOR_OFFSET, w["hi"] + PREDICTOR_OFFSET, step)]
    picks += [(lo, "end of the range"), (hi, "end of the range")]
    out = []
    for w, why in picks:
        if w <= 0:
            continue
        if all(abs(w - o["omega"]) >= MERGE for o in out):
            near = nearest_band(w, band_list)
            out.append({"omega": round(float(w), 2), "N": None if near is None else int(near["N"]),
                        "mode": None if near is None else near.get("mode"),
                        **({"memory": near.get("memory")} if near is not None and "memory" in near else {}),
                        "reason": why})
    return sorted(out, key=lambda o: o["omega"])


def nearest_band(omega: float, band_list: list[dict]) -> dict | None:
    """The scanned band whose ω_N is nearest ``omega`` (None without bands)."""
    if not band_list:
        return None
    return min(band_list, key=lambda b: abs(b["omega_N"] - omega))



def deciding_speeds(rows: list[dict]) -> list[float]:
    """The speeds of one band that the finer mesh checks: its largest σ and its σ nearest zero (rad/s)."""
    ok = [r for r in rows if r.get("sigma") is not None and math.isfinite(r["sigma"])]
    if not ok:
        return []
    top = max(ok, key=lambda r: r["sigma"])["omega"]
    zero = min(ok, key=lambda r: abs(r["sigma"]))["omega"]
    return sorted({top, zero})
