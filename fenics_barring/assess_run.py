"""The ``assess`` command: predictor map, the explicit runs its rules ask for, assessment.json and report.md.

The rules are :mod:`fenics_barring.assess`; the report :mod:`fenics_barring.assess_report`. Every
explicit run is the ordinary ``run`` command in a child process (:func:`fenics_barring.sweep.run_one`,
through a process or MPI pool): a finished run (``summary.json``) is skipped, an interrupted one
continues from its checkpoint, so the same command again resumes. Layout of ``DIR``:
``runs/omega-<ω>-dt``, ``-half`` (Δt/2), ``-fine`` (next finer mesh), ``runs/margin-<F>-omega-<ω>-dt|half``,
``runs/forced-omega-<ω>``; ``prediction_map.json`` (the predictor's map), ``assessment.json``, ``report.md``,
``assessment.png|pdf``.
"""

from __future__ import annotations

import json
import logging
import math
import shlex
import time
from concurrent.futures import as_completed
from pathlib import Path

import numpy as np

from fenics_barring import assess, config, sweep
from fenics_barring.errors import InputError
from fenics_barring.io import jsonable, write_json

log = logging.getLogger("fenics_barring")



def _run_dirs(out: Path, omega: float, tag: str) -> Path:
    return out / "runs" / f"omega-{omega:.2f}-{tag}"


def _execute(tasks: list[dict], workers: int, executor: str, stage: str) -> None:
    """Run ``tasks`` (:func:`sweep.run_one` dicts) through the pool, logging one line per finished run."""
    if not tasks:
        return
    t0 = time.perf_counter()
    with sweep.make_executor(executor, workers) as pool:
        futures = {pool.submit(sweep.run_one, t): t for t in tasks}
        for k, fut in enumerate(as_completed(futures), 1):
            res, task = fut.result(), futures[fut]
            how = "already finished" if res.get("skipped") else res.get("action", "")
            log.info("[%s %d/%d, %.0f s] %s: %s (%s)", stage, k, len(tasks), time.perf_counter() - t0,
                     Path(task["out"]).name, res["status"], how)


def _fit(run: Path) -> dict:
    """σ, f, R² of a finished run (NaN for a run that did not finish)."""
    if not (run / "summary.json").exists():
        return {"sigma": math.nan, "freq_hz": math.nan, "r2": math.nan, "energy_error": math.nan}
    summary = json.loads((run / "summary.json").read_text())
    return {**sweep.run_fit(run), "energy_error": summary.get("max_rel_energy_error", math.nan)}


def _command(case_ref: str, overrides, out: Path) -> str:
    return shlex.join(["python", "-m", "fenics_barring", "run", "--case", str(case_ref), "--out", str(out),
                       *[x for item in overrides for x in ("--set", item)]])


def _forced_fit(run: Path, nu: float, omega: float) -> dict:
    """The steady ν f_r line (m) of a finished forced run beside its free vibration (fit over [20 ms, end],
    :func:`fenics_barring.analysis.fit_free_and_forced`)."""
    from fenics_barring import analysis, plots
    if not (run / "summary.json").exists():
        return {"amplitude": math.nan, "r2": math.nan}
    cols = plots.read_series(run / "timeseries.h5")
    fit = analysis.fit_free_and_forced(np.asarray(cols["t"]), np.asarray(cols["y"]), nu * omega / (2 * math.pi),
                                       t0=0.02)
    return {"amplitude": fit.forced_amplitude, "r2": fit.r2, "free_sigma": fit.sigma, "free_f": fit.f}


def _nearest(x, y, x0: float):
    """y at the x nearest x0 (None where y is NaN)."""
    v = float(np.asarray(y)[int(np.argmin(np.abs(np.asarray(x) - x0)))])
    return v if math.isfinite(v) else None


def prepare(case_ref: str, overrides, omegas, end_time: float = assess.END_TIME) -> dict:
    """Load and check everything before anything is written: the user's case, the explicit run's
    overrides (with the recommended numerical damping), the predictor's case. Raises InputError."""
    from fenics_barring.numerical_damping import RECOMMENDED
    case = config.load_case(case_ref, overrides)
    if not end_time >= 0.04:
        raise InputError(f"--end-time {end_time:g} s must be >= 0.04 s (the fit of the vibration after the kick at "
                         "15 ms needs [20 ms, 40 ms] at least)")
    base = [*overrides, *assess.explicit_base(case, end_time, RECOMMENDED)]
    sf = config.load_case(case_ref, base).solver.safety_factor
    xcase = config.load_case(case_ref, base + assess.speed_overrides(float(omegas[0]), sf / 2))
    fine = assess.finer_preset(xcase.mesh.preset)
    if fine is not None:
        config.load_case(case_ref, base + assess.speed_overrides(float(omegas[0]), sf, fine))
    ref = case.source if case.source is not None else case_ref
    return {"case": case, "xcase": xcase, "base": base, "safety_factor": sf, "fine": fine, "ref": str(ref),
            "damping": list(RECOMMENDED)}


def predictor(prep: dict, omegas) -> tuple:
    """(model, map, resonance peaks) of the explicit runs' round case over ``omegas`` plus its peaks ω*_N."""
    from fenics_barring import nip as nipmod
    from fenics_barring import predict
    xcase = prep["xcase"]
    nip = nipmod.nip_result(xcase)
    model = predict.DelayModel.from_nip(nip, xcase)
    omegas = np.asarray(omegas, float)
    peaks = []
    if model.taus.size:
        peaks = predict.peaks_in_range(model, omegas)
        omegas = np.unique(np.concatenate([omegas, [p.omega for p in peaks]]))
    return model, predict.stability_map(model, omegas), peaks


def _check_request(path: Path, request: dict) -> None:
    """InputError if ``path`` (a resumed DIR's request.json) holds another request: its finished runs were made
    with other options (case, --set, speeds, --end-time or the recommended damping) and must not be reused."""
    if not path.exists():
        return
    try:
        before = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise InputError(f"{path}: unreadable ({err}); use a fresh --out") from None
    changed = [key for key in request if before.get(key) != request[key]]
    if changed:
        raise InputError(f"{path.parent} holds an assessment made with other {', '.join(changed)}; its runs would be "
                         "reused: use a fresh --out")


def run_assess(case_ref: str, overrides, omegas, out_dir: Path, workers: int = 1, executor: str = "process",
               end_time: float = assess.END_TIME, argv=None) -> dict:
    """The whole assessment (module docstring); returns the content of assessment.json."""
    t_start = time.perf_counter()
    prep = prepare(case_ref, overrides, omegas, end_time)
    case, base, sf, ref = prep["case"], prep["base"], prep["safety_factor"], prep["ref"]
    out = Path(out_dir)
    request = {"case": str(ref), "overrides": list(overrides), "omega": [float(w) for w in omegas],
               "end_time": float(end_time), "numerical_damping": list(prep["damping"])}
    _check_request(out / "request.json", request)
    model, m, peaks = predictor(prep, omegas)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "request.json", request)
    write_json(out / "prediction_map.json", m.to_dict())
    log.info("predictor: f_n = %.2f Hz, %d speeds, %d bands, peaks %s", model.natural_frequency, m.omega.size,
             m.orders.size, ", ".join(f"N={p.N}: {p.omega:.2f}" for p in peaks) or "none")
    speeds = assess.select_speeds(m)
    for s in speeds:
        log.info("explicit speed %.2f rad/s (N = %d): %s", s["omega"], s["N"], s["reason"])

    # margin of the most dangerous band
    w_star, n_star = assess.most_dangerous(m)
    margins = {w: assess.loss_margin(model, prep["xcase"].material, m.omega, n_star, w_star, w)
               for w in ("near", "all")}
    for w, mg in margins.items():
        log.info("margin (%s terms, tau = %s s): %s", w, ", ".join(f"{t:g}" for t in mg["terms_tau"]) or "none",
                 mg["statement"])

    # forced response from the stated imperfections
    forced = assess.forced_response(model, case.imperfection, np.arange(m.omega.min(), m.omega.max() + 1e-9, 0.05),
                                    case.geometry.outer_radius, case.geometry.lower_radius)

    tasks, cmds = [], {}

    def add(run_dir: Path, omega: float, items: list[str]):
        tasks.append({"case": ref, "omega": float(omega), "out": str(run_dir), "overrides": items})
        cmds[run_dir.name] = _command(ref, items, run_dir)

    for s in speeds:
        add(_run_dirs(out, s["omega"], "dt"), s["omega"], [*base, *assess.speed_overrides(s["omega"], sf)])
        add(_run_dirs(out, s["omega"], "half"), s["omega"], [*base, *assess.speed_overrides(s["omega"], sf / 2)])
    near = margins["near"]
    confirm = []
    if near["factor"] is not None and near["terms_tau"]:
        for f in assess.confirm_factors(near["factor"], near["admissible_max"]):
            mat = assess.scaled_material(prep["xcase"].material, near["terms_tau"], f)
            for tag, safety in (("dt", sf), ("half", sf / 2)):
                d = out / "runs" / f"margin-{f:.4g}-omega-{near['omega']:.2f}-{tag}"
                add(d, near["omega"], [*base, *mat, *assess.speed_overrides(near["omega"], safety)])
            confirm.append({"factor": f, "omega": near["omega"], "overrides": mat})
    log.info("%d explicit runs (finished ones are skipped)", len(tasks))
    _execute(tasks, workers, executor, "runs")

    fits = {s["omega"]: (_fit(_run_dirs(out, s["omega"], "dt")), _fit(_run_dirs(out, s["omega"], "half")))
            for s in speeds}
    fine_tasks = []
    for s in speeds:
        a, b = fits[s["omega"]]
        if assess.needs_fine(a["sigma"], b["sigma"], (a["r2"], b["r2"])) and prep["fine"] is not None:
            d = _run_dirs(out, s["omega"], "fine")
            items = [*base, *assess.speed_overrides(s["omega"], sf, prep["fine"])]
            fine_tasks.append({"case": ref, "omega": s["omega"], "out": str(d), "overrides": items})
            cmds[d.name] = _command(ref, items, d)
    if fine_tasks:
        log.info("%d speeds disagree between dt and dt/2: running them on the %s mesh", len(fine_tasks), prep["fine"])
    forced_check = None
    if forced:
        # the explicit resonance lies where the explicit frequency meets ν f_r: the predicted peak speed scaled by
        # the explicit/predicted frequency ratio, the explicit frequency interpolated between the explicit speeds
        top = max(forced, key=lambda h: h["amplitude_peak"])
        known = [(x["omega"], fits[x["omega"]][1]["freq_hz"]) for x in speeds
                 if math.isfinite(fits[x["omega"]][1]["freq_hz"])]
        f_exp = float(np.interp(top["omega_peak"], *zip(*known))) if known else math.nan
        f_pred = float(np.interp(top["omega_peak"], m.omega, m.core_freq))
        w = round(top["omega_peak"] * (f_exp / f_pred if math.isfinite(f_exp) else 1.0), 2)
        d = out / "runs" / f"forced-omega-{w:.2f}"
        items = [*overrides, *[x for x in base[len(overrides):] if not x.startswith(("imperfection.", "load.kick"))],
                 "load.kick_impulse=0.0", f"end_time={max(end_time, assess.FORCED_END_TIME)!r}",
                 *assess.speed_overrides(w, sf)]
        fine_tasks.append({"case": ref, "omega": w, "out": str(d), "overrides": items})
        cmds[d.name] = _command(ref, items, d)
        forced_check = {"nu": top["nu"], "omega_predicted": top["omega_peak"], "omega": w,
                        "frequency_ratio": f_exp / f_pred, "predicted": top["amplitude_peak"], "run": d}
    _execute(fine_tasks, workers, executor, "second")

    rows = []
    for s in speeds:
        a, b = fits[s["omega"]]
        fd = _run_dirs(out, s["omega"], "fine")
        c = _fit(fd) if (fd / "summary.json").exists() or any(t["out"] == str(fd) for t in fine_tasks) else None
        cls, sig, unc = assess.classify(a["sigma"], b["sigma"], None if c is None else c["sigma"],
                                        (a["r2"], b["r2"], 1.0 if c is None else c["r2"]))
        rows.append({**s, "sigma": a["sigma"], "sigma_half_dt": b["sigma"],
                     "sigma_fine": None if c is None else c["sigma"], "freq_hz": b["freq_hz"],
                     "r2": [a["r2"], b["r2"], None if c is None else c["r2"]], "class": cls, "sigma_best": sig,
                     "energy_error": float(np.nanmax([x["energy_error"] for x in (a, b, c) if x is not None])),
                     "uncertainty": unc,
                     "predicted_core_sigma": float(np.interp(s["omega"], m.omega, m.core_sigma)),
                     "predicted_sigma_N": _nearest(m.omega, m.sigma[:, s["N"] - 1], s["omega"])})
        log.info("omega %.2f rad/s: sigma %+.3f (dt) %+.3f (dt/2)%s 1/s -> %s (%+.3f +- %.3f)", s["omega"], a["sigma"],
                 b["sigma"], "" if c is None else f" {c['sigma']:+.3f} ({prep['fine']})", cls, sig, unc)
    slow = (m.regeneration >= 1.0) & (m.regeneration_tau > end_time)
    v, why = assess.verdict([r["class"] for r in rows], bool(np.any(slow)))

    for cf in confirm:
        runs = [out / "runs" / f"margin-{cf['factor']:.4g}-omega-{cf['omega']:.2f}-{t}" for t in ("dt", "half")]
        a, b = _fit(runs[0]), _fit(runs[1])
        cf.update(sigma=a["sigma"], sigma_half_dt=b["sigma"],
                  **dict(zip(("class", "sigma_best", "uncertainty"),
                             assess.classify(a["sigma"], b["sigma"], None, (a["r2"], b["r2"])))))
    if len(confirm) == 2:
        # the side of the crossing that holds F = 1 keeps the roll's present state: below a crossing above 1
        # the roll decays (it does at F = 1), above a crossing below 1 it grows (it bars at F = 1)
        want = ("decays", "grows")
        near["confirmed"] = (confirm[0]["class"], confirm[1]["class"]) == want
    near["confirming_runs"] = confirm
    if forced_check is not None:
        fc = _forced_fit(forced_check.pop("run"), forced_check["nu"], forced_check["omega"])
        forced_check.update(explicit=fc["amplitude"], fit_r2=fc["r2"])
    result = {
        "case": case.name, "verdict": v, "verdict_reason": why,
        "omega_range": [float(np.min(omegas)), float(np.max(omegas))],
        "omega_step": float(np.min(np.diff(omegas))) if len(omegas) > 1 else None,
        "speeds": rows,
        "margin": {"definition": (
            "F = the factor on the Prony weights g_i, k_i of the cover's terms near the revolution time "
            f"T = 2 pi/omega (T/{assess.NEAR_T:g} <= tau <= {assess.NEAR_T:g} T; 'all': every term) at which the "
            "predictor's largest root of the most dangerous polygon band N crosses zero somewhere in the range; "
            "searched from F = 1 towards barring for a stable roll (towards 0 for a barring one) over admissible "
            "covers only (sum g < 1, sum k < 1)"), **near, "all_terms": margins["all"]},
        "forced_response": {"definition": "steady core vibration |Y_nu| (m) driven by each stated imperfection "
                            "harmonic through the predictor's dynamic nip, Y = K_n(i nu omega) D_nu / D(i nu omega)",
                            "harmonics": [{k: h[k] for k in ("nu", "amplitude_in", "omega_peak", "amplitude_peak")}
                                          for h in forced], "explicit_check": forced_check},
        "rules": {"sigma_near": assess.SIGMA_NEAR, "regen_near": assess.REGEN_NEAR, "rel_tol": assess.REL_TOL,
                  "abs_tol": assess.ABS_TOL, "r2_min": assess.R2_MIN, "end_time": end_time,
                  "safety_factor": sf, "fine_preset": prep["fine"], "numerical_damping": prep["damping"]},
        "predictor": {"natural_frequency_hz": model.natural_frequency,
                      "resonance_peaks": [p.to_dict() for p in peaks],
                      "max_sigma": float(np.nanmax(m.sigma)), "max_core_sigma": float(np.nanmax(m.core_sigma))},
        "commands": {"assess": shlex.join(["python", "-m", "fenics_barring", "assess", *(argv or [])]),
                     "runs": cmds},
        "wall_s": time.perf_counter() - t_start,
    }
    result = jsonable(result)
    write_json(out / "assessment.json", result)
    from fenics_barring import assess_report
    assess_report.write_report(out, result, m, forced)
    log.info("verdict: %s (%s); wrote %s and %s", v, why, out / "assessment.json", out / "report.md")
    return result

