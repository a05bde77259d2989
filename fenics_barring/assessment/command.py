"""The ``assess`` command, step by step: plan, predictor, explicit scan, mesh check, classes, verdict, margins.

:func:`run_assess` reads as the sequence (docs/assess.md). Layout of ``DIR``: ``request.json`` (the options,
so that a rerun with others is refused), ``prediction_map.json``, ``runs/*`` (:mod:`.runs`),
``assessment.json``, ``report.md``, ``assessment.png|pdf`` (:mod:`.report`).

With a mating roll on its own support the kicked roll rings in the pair's two coupled vertical modes: the run
at the case's speed gives both explicit frequencies (:func:`.runs.pair_frequencies`, from the predictor's),
the bands of both are scanned (:func:`.scan.mode_bands`), every run gives both modes' σ (:func:`.runs.growth`),
each classed in its own mode's nearest band (a speed grows if either mode grows), and each band is named by its
mode's shape (:func:`.rules.mode_shape`, from the
predictor's eigenvector on the elastic nip). A fixed mating roll has one mode, ``core``, the upper roll's.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import shlex
import time
from pathlib import Path

import numpy as np

from fenics_barring import config
from fenics_barring.assessment import forced as forcedmod
from fenics_barring.assessment import margins, rules, runs, scan
from fenics_barring.errors import InputError
from fenics_barring.io import jsonable, write_json
from fenics_barring.numerical_damping import StiffnessDamping, needs_damping

log = logging.getLogger("fenics_barring")

#: the temperature and loss margins of two covered rolls: not computed (their predictor's margins scale one cover)
TWO_COVERS_MARGIN = {"statement": "not computed for two covered rolls (the margins' predictor scales one cover's "
                                  "Prony series)"}
#: the forced response of two covered rolls: not computed (its predictor is one cover's dynamic nip)
TWO_COVERS_FORCED = ("not computed for two covered rolls (the forced response's predictor is one cover's dynamic "
                     "nip)")


# ---------------------------------------------------------------------------------- the plan
def prepare(case_ref: str, overrides, omegas, end_time: float = runs.END_TIME, step: float = scan.STEP,
            halfwidth: float = scan.HALFWIDTH) -> dict:
    """Load and check everything before anything is written: the user's case, the explicit runs' base
    overrides, the meshes and their numerical damping (only where the cover needs it). Raises InputError."""
    from fenics_barring.material import dilatational_speed, Prony
    from fenics_barring.mesh import PRESETS
    case = config.load_case(case_ref, overrides)
    if not end_time >= runs.MIN_END_TIME:
        raise InputError(f"--end-time {end_time:g} s must be >= {runs.MIN_END_TIME:g} s (the fit of the vibration "
                         f"after the kick at 15 ms needs 20 ms of record from {runs.FIT_START:g} s)")
    if not 0 < step <= scan.MAX_STEP:
        raise InputError(f"--scan-step {step:g} rad/s must be in (0, {scan.MAX_STEP:g}]")
    if not halfwidth >= 0:
        raise InputError(f"--scan-halfwidth {halfwidth:g} rad/s must be >= 0")
    base = [*overrides, *runs.explicit_base(case, end_time)]
    xcase = config.load_case(case_ref, base)
    mesh, fine = xcase.mesh.preset, runs.finer_preset(xcase.mesh.preset)

    covers = [xcase.material] + ([xcase.mating_material] if xcase.mating_roll.covered else [])

    def damping(preset):
        # the highest mode of the mesh, 2 c_d / h with h its outer element size: a lower bound of ω_max (of each
        # cover: two covered rolls run on the same preset, mesh.preset for both)
        def undamped(mat):
            p = Prony.from_material(mat)
            return needs_damping(mat, 2.0 * dilatational_speed(p.G0, p.K0, mat.density) / PRESETS[preset].size_outer)
        return StiffnessDamping.for_mesh(preset) if any(undamped(mat) for mat in covers) else StiffnessDamping()

    plan = {"case": case, "xcase": xcase, "base": base, "safety_factor": xcase.solver.safety_factor, "mesh": mesh,
            "fine": fine, "damping": {mesh: damping(mesh), **({fine: damping(fine)} if fine else {})},
            "ref": str(case.source if case.source is not None else case_ref), "end_time": float(end_time),
            "step": float(step), "halfwidth": float(halfwidth), "covered": xcase.mating_roll.covered}
    for preset in (mesh, fine):
        if preset is not None:   # every run's overrides are valid
            config.load_case(case_ref, _run(plan, float(omegas[0]), preset).overrides(base))
    return plan


def _run(plan: dict, omega: float, mesh: str | None = None, tag: str = "", half: bool = False, extra=(),
         end_time=None) -> runs.Run:
    mesh = mesh or plan["mesh"]
    sf = plan["safety_factor"] / (2 if half else 1)
    both = (f"mating_roll.mesh.preset={mesh}",) if plan["covered"] else ()   # two covers: both on the run's preset
    return runs.Run(omega=float(omega), mesh=mesh, safety_factor=sf, damping=plan["damping"][mesh],
                    extra=(*both, *extra), tag=tag or ("half" if half else ""), end_time=end_time)


def predictor(plan: dict, omegas) -> tuple:
    """(model, map, resonance peaks) of the explicit runs' round case over ``omegas`` plus its peaks ω*_N; for two
    covered rolls the two-cover model (:class:`fenics_barring.predict.TwoCovers`: both memories, each band N of its
    map the roots with N ω ≈ Im s, the mating memory's among them) and no peaks."""
    from fenics_barring import nip as nipmod
    from fenics_barring import predict
    xcase = plan["xcase"]
    if plan["covered"]:
        model = predict.TwoCovers.from_case(xcase)
        return model, predict.stability_map(model, np.asarray(omegas, float)), []
    model = predict.DelayModel.from_nip(nipmod.nip_result(xcase), xcase)
    omegas = np.asarray(omegas, float)
    peaks = predict.peaks_in_range(model, omegas) if model.taus.size else []
    omegas = np.unique(np.concatenate([omegas, [p.omega for p in peaks]]))
    return model, predict.stability_map(model, omegas), peaks


def _check_request(path: Path, request: dict) -> None:
    """InputError if ``path`` (a resumed DIR's request.json) holds another request: its finished runs were made
    with other options and must not be reused."""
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


# ---------------------------------------------------------------------------------- the steps
def one_nip(model):
    """The predictor's one-nip model of the pair's coupled modes: ``model`` itself for one cover, for two covered
    rolls the upper roll's with the two covers' static nips in series (:attr:`fenics_barring.predict.TwoCovers.
    k_series`), whose modes are :meth:`~fenics_barring.predict.TwoCovers.pair_modes`."""
    from fenics_barring.predict import TwoCovers
    if isinstance(model, TwoCovers):
        return dataclasses.replace(model.upper, k_n=model.k_series)
    return model


def _modes(plan, m, model, d_case) -> list[dict]:
    """The explicit modes whose bands are scanned, ascending in frequency: [{"name", "f" (Hz, explicit),
    "f_predicted", "upper_share", "shape"}]; the upper roll's alone on a fixed mating roll, the pair's two coupled
    modes on a sprung one (named as the predictor's roots, "core" and "mating")."""
    model = one_nip(model)
    if model.mating is None:
        f_n = runs.growth(d_case)["freq_hz"]
        f_pred = float(np.interp(plan["case_omega"], m.omega, m.core_freq))
        if not math.isfinite(f_n):
            f_n = f_pred
            log.warning("the run at the case's speed gave no frequency: bands placed at the predictor's core root, "
                        "%.2f Hz", f_n)
        return [{"name": "core", "f": f_n, "f_predicted": f_pred, "upper_share": 1.0, "shape": rules.mode_shape(1.0)}]
    pred = [(s.imag / (2 * math.pi), name) for s, name in model.pair_modes()]
    try:
        freqs = runs.pair_frequencies(d_case, [f for f, _ in pred])
    except (ValueError, OSError) as err:
        freqs = [f for f, _ in pred]
        log.warning("the run at the case's speed gave no pair frequencies (%s): bands placed at the predictor's "
                    "%s Hz", err, ", ".join(f"{f:.2f}" for f in freqs))
    return [{"name": name, "f": f, "f_predicted": fp, "upper_share": q, "shape": rules.mode_shape(q)}
            for f, (fp, name), q in zip(freqs, pred, model.upper_share())]


def _scan_speeds(plan, m, modes, lo, hi) -> tuple[list, list, list]:
    """(bands, speeds, predicted windows in the range): every band of every mode whose explicit resonance lies in
    the range, and the speeds that scan them."""
    shape = {md["name"]: md for md in modes}
    found = (scan.cover_bands(modes, plan["speed_ratio"], lo, hi, plan["halfwidth"]) if plan["covered"]
             else scan.mode_bands(modes, lo, hi, plan["halfwidth"]))
    band_list = [{**b, "shape": shape[b["mode"]]["shape"], "upper_share": shape[b["mode"]]["upper_share"]}
                 for b in found]
    pw = [w for w in rules.predicted_windows(m) if w["hi"] >= lo and w["lo"] <= hi]
    speeds = scan.speeds(band_list, pw, plan["case_omega"], lo, hi, plan["step"])
    return band_list, speeds, pw


def _mode_speeds(speeds, band_list, modes, pair: bool) -> list[dict]:
    """What is classed: each speed (the upper roll alone), or each speed of each pair mode, in that mode's band
    whose ω_N is nearest (N None where the mode has no band in the range)."""
    if not pair:
        return speeds
    out = []
    for s in speeds:
        for md in modes:
            near = scan.nearest_band(s["omega"], [b for b in band_list if b["mode"] == md["name"]])
            row = {**s, "N": None if near is None else int(near["N"]), "mode": md["name"]}
            row.pop("memory", None)   # the roll of this mode's nearest band, not of the speed's
            if near is not None and "memory" in near:
                row["memory"] = near["memory"]
            out.append(row)
    return out


def _of_mode(g: dict | None, name) -> dict | None:
    """The estimate of pair mode ``name`` of a run's :func:`.runs.growth` ``g`` (``g`` itself without pair modes)."""
    if g is None or not g.get("pair_modes"):
        return g
    return {**g, **next(d for d in g["pair_modes"] if d["name"] == name)}


def _rows(plan, speeds, fits, checks, model) -> list[dict]:
    """One row per entry of ``speeds`` (:func:`_mode_speeds`): the rates of its mode, the uncertainty and the class
    (:mod:`.rules`)."""
    window = plan["end_time"] - runs.FIT_START
    views = []
    for s in speeds:
        c = checks.get(s["omega"])
        views.append((s, _of_mode(fits[s["omega"]], s["mode"]),
                      None if c is None else {k: _of_mode(v, s["mode"]) for k, v in c.items()}))
    mesh_term = {}
    for s, a, c in views:
        if c is not None and c["fine"] is not None and math.isfinite(c["fine"]["sigma"]) and math.isfinite(a["sigma"]):
            key = scan.band_key(s)
            mesh_term[key] = max(mesh_term.get(key, 0.0), abs(c["fine"]["sigma"] - a["sigma"]))
    rows, nip1 = [], one_nip(model)
    for s, a, c in views:
        use, mesh = a, plan["mesh"]
        dt_change = mesh_change = math.nan
        if c is not None:
            if c["fine"] is not None and c["fine"]["determined"]:
                use, mesh = c["fine"], plan["fine"]
                mesh_change = abs(c["fine"]["sigma"] - a["sigma"])
            if c["half"] is not None:
                dt_change = abs(c["half"]["sigma"] - a["sigma"])
        else:
            mesh_change = mesh_term.get(scan.band_key(s), math.nan)
        bias = plan["damping"][mesh].core_bias(use["freq_hz"] if math.isfinite(use["freq_hz"]) else
                                                nip1.natural_frequency, nip1.spring, nip1.k_n)
        u = rules.uncertainty(use["sigma_err"], dt_change, mesh_change, bias) if math.isfinite(use["sigma_err"]) \
            else math.nan
        cls = rules.classify(use["sigma"], u, window, use["determined"])
        rows.append({**s, "sigma": use["sigma"], "sigma_err": u, "fit_err": use.get("fit_err", math.nan),
                     "window_change": use.get("window_change", math.nan), "mesh": mesh,
                     "class": cls, "freq_hz": use["freq_hz"], "r2": use["r2"],
                     "sigma_coarse": a["sigma"],
                     "sigma_fine": None if c is None or c["fine"] is None else c["fine"]["sigma"],
                     "sigma_half_dt": None if c is None or c["half"] is None else c["half"]["sigma"],
                     "dt_change": dt_change, "mesh_change": mesh_change, "damping_bias": bias,
                     "reason_unresolved": use["reason"] if cls == "unresolved" else "",
                     "energy_error": a["energy_error"]})
    return rows


def _per_speed(rows) -> list[dict]:
    """One {"omega", "class"} per speed: "grows" if any of its rows (a pair's two modes) grows, "decays" if all
    decay, else the class of a row that does not decay."""
    classes = {}
    for r in rows:
        classes.setdefault(r["omega"], []).append(r["class"])

    def one(cs):
        if "grows" in cs:
            return "grows"
        return next((c for c in cs if c != "decays"), "decays")
    out = {w: one(cs) for w, cs in classes.items()}
    return [{"omega": w, "class": c} for w, c in sorted(out.items())]


def _band_summary(band_list, rows, plan) -> list[dict]:
    out = []
    for b in band_list:
        mine = [r for r in rows if scan.band_key(r) == scan.band_key(b)]
        ok = [r for r in mine if math.isfinite(r["sigma"])]
        top = max(ok, key=lambda r: r["sigma"]) if ok else None
        meshes = sorted({r["mesh"] for r in mine}, key=list(config.MESH_PRESETS)[::-1].index)
        of = f" of the {b['mode']} mode ({b['shape']})" if plan["pair"] else ""
        pair = {"label": f"band {scan.band_name(b)}{of}"} if plan["pair"] or plan["covered"] else {}
        if plan["covered"]:   # two covers: the band of one roll's cover, N ω = 2π f or M ω_l = 2π f
            pair["memory"] = b["memory"]
        out.append({"N": b["N"], "mode": b["mode"], "shape": b["shape"], "upper_share": b["upper_share"], **pair,
                    "omega_N": b["omega_N"], "interval": b["interval"],
                    "scanned": [min(r["omega"] for r in mine), max(r["omega"] for r in mine)] if mine else None,
                    "largest_sigma": None if top is None else top["sigma"],
                    "largest_sigma_omega": None if top is None else top["omega"],
                    "speeds": [r["omega"] for r in mine], "classes": [r["class"] for r in mine], "meshes": meshes})
    return out


def _predictor_errors(pw, rows) -> list[str]:
    """The predictor's windows the scan does not confirm, and explicit growth outside every predicted window."""
    out = []
    for w in pw:
        lo, hi = w["lo"] - scan.PREDICTOR_OFFSET, w["hi"] + scan.PREDICTOR_OFFSET
        if not any(r["class"] == "grows" and lo <= r["omega"] <= hi for r in rows):
            out.append(f"predicted window of N = {w['N']} ({w['lo']:.2f}–{w['hi']:.2f} rad/s): no scanned speed "
                       f"within ±{scan.PREDICTOR_OFFSET:g} rad/s of it grows")
    for r in rows:
        if r["class"] == "grows" and not any(w["lo"] - scan.PREDICTOR_OFFSET <= r["omega"] <= w["hi"] +
                                             scan.PREDICTOR_OFFSET for w in pw):
            out.append(f"explicit growth at {r['omega']:.2f} rad/s (σ = {r['sigma']:+.3f} 1/s) outside every "
                       "predicted window")
    return out


def _loss_margin(plan, model, m, bands, batch, f_ratio) -> tuple[dict, list]:
    """The loss margin of the band with the largest explicit σ, and its confirming runs (added to ``batch``)."""
    top = max((b for b in bands if b["largest_sigma"] is not None), key=lambda b: b["largest_sigma"], default=None)
    if top is None:
        return {"statement": "no explicit rate: no loss margin", "factor": None, "confirmed": False}, []
    N, w_ref = top["N"], top["largest_sigma_omega"]
    near = margins.loss_margin(model, plan["xcase"].material, m.omega, N, w_ref, "near")
    near["all_terms"] = margins.loss_margin(model, plan["xcase"].material, m.omega, N, w_ref, "all")
    confirm = []
    if near["factor"] is not None and near["terms_tau"] and math.isfinite(near["omega"]):
        # the predictor's crossing speed moved to the explicit model's resonance: × f_explicit / f_predictor
        w = round(near["omega"] * f_ratio, 2)
        for f in margins.confirm_factors(near["factor"], near["admissible_max"]):
            mat = margins.scaled_material(plan["xcase"].material, near["terms_tau"], f)
            d = batch.add(_run(plan, w, tag=f"margin-{f:.4g}", extra=mat))
            confirm.append({"factor": f, "omega": w, "overrides": mat, "run": d})
    return near, confirm


def _forced_check(plan, forced, m, fits, batch, overrides):
    """The explicit run at the explicit resonance of the largest stated harmonic (added to ``batch``)."""
    if not forced:
        return None
    top = max(forced, key=lambda h: h["amplitude_peak"])
    known = sorted((w, f["freq_hz"]) for w, f in fits.items() if math.isfinite(f["freq_hz"]))
    f_exp = float(np.interp(top["omega_peak"], *zip(*known))) if known else math.nan
    f_pred = float(np.interp(top["omega_peak"], m.omega, m.core_freq))
    w = round(top["omega_peak"] * (f_exp / f_pred if math.isfinite(f_exp) else 1.0), 2)
    # the case's own imperfections and no kick, for FORCED_END_TIME
    keep = [x for x in plan["base"][len(overrides):] if not x.startswith(("imperfection.", "load.kick"))]
    r = runs.Run(omega=w, mesh=plan["mesh"], safety_factor=plan["safety_factor"], damping=plan["damping"][plan["mesh"]],
                 extra=("load.kick_impulse=0.0",), tag="forced",
                 end_time=max(plan["end_time"], runs.FORCED_END_TIME))
    d = runs.run_dir(batch.out, r)
    items = [*overrides, *keep, *r.overrides([])]
    batch.tasks.append({"case": batch.case_ref, "omega": w, "out": str(d), "overrides": items})
    batch.commands[d.name] = runs.command(batch.case_ref, items, d)
    return {"nu": top["nu"], "omega_predicted": top["omega_peak"], "omega": w,
            "frequency_ratio": f_exp / f_pred, "predicted": top["amplitude_peak"], "run": d}


def _forced_fit(run: Path, nu: float, omega: float) -> dict:
    """The steady ν f_r line (m) of a finished forced run beside its free vibration (fit over [20 ms, end],
    :func:`fenics_barring.analysis.fit_free_and_forced`: the stated imperfection is a source at ν f_r)."""
    from fenics_barring import analysis, plots
    if not (run / "summary.json").exists():
        return {"amplitude": math.nan, "r2": math.nan}
    cols = plots.read_series(run / "timeseries.h5")
    fit = analysis.fit_free_and_forced(np.asarray(cols["t"]), np.asarray(cols["y"]), nu * omega / (2 * math.pi),
                                       t0=runs.FIT_START)
    return {"amplitude": fit.forced_amplitude, "r2": fit.r2}


# ---------------------------------------------------------------------------------- the command
def run_assess(case_ref: str, overrides, omegas, out_dir: Path, workers: int = 1, executor: str = "process",
               end_time: float = runs.END_TIME, step: float = scan.STEP, halfwidth: float = scan.HALFWIDTH,
               argv=None) -> dict:
    """The whole assessment (module docstring); returns the content of assessment.json."""
    t_start = time.perf_counter()
    plan = prepare(case_ref, overrides, omegas, end_time, step, halfwidth)
    case, out = plan["case"], Path(out_dir)
    lo, hi = float(np.min(omegas)), float(np.max(omegas))
    plan["case_omega"] = float(case.rotation.to_schedule().values[-1]) if case.rotation.schedule != "constant" \
        else float(case.rotation.omega)
    plan["pair"] = case.mating_roll.sprung
    request = {"case": plan["ref"], "overrides": list(overrides), "omega": [float(w) for w in omegas],
               "end_time": float(end_time), "scan_step": float(step), "scan_halfwidth": float(halfwidth),
               "numerical_damping": {k: v.beta for k, v in plan["damping"].items()}}
    _check_request(out / "request.json", request)

    # 1. the predictor's map: it guides the scan, it decides nothing
    model, m, peaks = predictor(plan, omegas)
    plan["speed_ratio"] = getattr(model, "speed_ratio", 1.0)   # two covers: ω_l/ω
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "request.json", request)
    write_json(out / "prediction_map.json", m.to_dict())
    log.info("predictor: elastic nipped f_n = %.2f Hz, %d speeds, %d bands, peaks %s", model.natural_frequency,
             m.omega.size, m.orders.size, ", ".join(f"N={p.N}: {p.omega:.2f}" for p in peaks) or "none")
    for mesh, d in plan["damping"].items():
        log.info("numerical damping on the %s mesh: %s", mesh, f"β = {d.beta:.3g} s" if d.beta else
                 "none (the cover's Prony series damps its highest modes)")

    # 2. the case's own speed gives the explicit f_n (both pair modes' on a sprung mating roll); every band with
    # its resonance in the range is scanned
    batch = runs.Batch(plan["ref"], plan["base"], out)
    d_case = batch.add(_run(plan, plan["case_omega"]))
    batch.execute(workers, executor, "case speed")
    modes = _modes(plan, m, model, d_case)
    pair = [{"name": md["name"], "f": md["f"]} for md in modes] if plan["pair"] else None
    f_n = next((md["f"] for md in modes if md["name"] == "core"), modes[-1]["f"])
    band_list, speeds, pw = _scan_speeds(plan, m, modes, lo, hi)
    classed = _mode_speeds(speeds, band_list, modes, plan["pair"])
    log.info("explicit modes %s: bands %s; %d speeds",
             ", ".join(f"{md['name']} {md['f']:.2f} Hz ({md['shape']})" for md in modes),
             ", ".join(f"{scan.band_name(b)} {b['mode']} (ω_N = {b['omega_N']:.2f})" for b in band_list) or "none",
             len(speeds))
    dirs = {s["omega"]: batch.add(_run(plan, s["omega"])) for s in speeds}
    batch.execute(workers, executor, "scan")
    fits = {w: runs.growth(d, pair) for w, d in dirs.items()}

    # 3. the mesh check (and the half step) at every band's deciding speeds
    checks = {}
    for b in band_list + [{"N": None, "mode": md["name"]} for md in modes] + [{"N": None, "mode": None}]:
        mine = [{"omega": s["omega"], "sigma": _of_mode(fits[s["omega"]], s["mode"])["sigma"]} for s in classed
                if scan.band_key(s) == scan.band_key(b)]
        for w in scan.deciding_speeds(mine):
            checks[w] = {"fine": batch.add(_run(plan, w, plan["fine"])) if plan["fine"] else None,
                         "half": batch.add(_run(plan, w, half=True))}
    geo, grid = case.geometry, np.arange(lo, hi + 1e-9, 0.05)
    forced = [] if plan["covered"] else forcedmod.forced_response(model, case.imperfection, grid, geo.outer_radius,
                                                                  geo.lower_radius)
    forced_check = _forced_check(plan, forced, m, fits, batch, overrides)
    batch.execute(workers, executor, "mesh check")
    checks = {w: {k: None if d is None else runs.growth(d, pair) for k, d in c.items()} for w, c in checks.items()}

    # 4. classes by size, bands, verdict
    rows = _rows(plan, classed, fits, checks, model)
    for r in rows:
        log.info("omega %.2f rad/s (N = %s, %s): sigma %+.3f +- %.3f 1/s (%s) -> %s", r["omega"], r["N"], r["mode"], r["sigma"],
                 r["sigma_err"], r["mesh"], r["class"])
    bands = _band_summary(band_list, rows, plan)
    outside = [r for r in rows if r["N"] is None]
    v, why = rules.verdict(bands, rules.slow_memory_growth(m, end_time),
                           {"speeds": [r["omega"] for r in outside], "classes": [r["class"] for r in outside]})
    meshes = sorted({plan["mesh"], *(r["mesh"] for r in rows)}, key=list(config.MESH_PRESETS)[::-1].index)
    why += f"; checked on the {' and '.join(meshes)} mesh" + ("es" if len(meshes) > 1 else "")

    # 5. margins, each confirmed by explicit runs or headed "not confirmed"
    f_pred = float(np.interp(plan["case_omega"], m.omega, m.core_freq))
    if plan["covered"]:
        loss, confirm = dict(TWO_COVERS_MARGIN, factor=None, confirmed=False), []
    else:
        loss, confirm = _loss_margin(plan, model, m, bands, batch, f_n / f_pred if f_pred > 0 else 1.0)
    batch.execute(workers, executor, "margins")
    window = plan["end_time"] - runs.FIT_START
    for cf in confirm:
        g = runs.growth(cf.pop("run"), pair)
        cf.update(sigma=g["sigma"], sigma_err=g["sigma_err"],
                  **{"class": rules.classify(g["sigma"], g["sigma_err"], window, g["determined"])})
    loss["confirmed"] = margins.loss_confirmed([c["class"] for c in confirm])
    loss["confirming_runs"] = confirm
    margin = {"speed": margins.speed_margin(_per_speed(rows), plan["case_omega"], case.geometry.outer_radius, step),
              "temperature": (dict(TWO_COVERS_MARGIN, available=False, confirmed=False) if plan["covered"] else
                              margins.temperature_margin(model, plan["xcase"].material, plan["case_omega"])),
              "loss": loss}
    if forced_check is not None:
        fc = _forced_fit(forced_check.pop("run"), forced_check["nu"], forced_check["omega"])
        forced_check.update(explicit=fc["amplitude"], fit_r2=fc["r2"])

    result = jsonable({
        "case": case.name, "verdict": v, "verdict_reason": why,
        "omega_range": [lo, hi], "omega_step": float(np.min(np.diff(omegas))) if len(omegas) > 1 else None,
        "case_omega": plan["case_omega"], "explicit_frequency_hz": f_n, "modes": modes,
        **({"speed_ratio": plan["speed_ratio"]} if plan["covered"] else {}),
        "speeds": rows, "bands": bands, "predicted_windows": pw, "predictor_errors": _predictor_errors(pw, rows),
        "margins": margin,
        "forced_response": {"definition": "steady core vibration |Y_nu| (m) driven by each stated imperfection "
                            "harmonic through the predictor's dynamic nip, Y = K_n(i nu omega) D_nu / D(i nu omega)",
                            "harmonics": [{k: h[k] for k in ("nu", "amplitude_in", "omega_peak", "amplitude_peak")}
                                          for h in forced], "explicit_check": forced_check,
                            **({"statement": TWO_COVERS_FORCED} if plan["covered"] else {})},
        "rules": {"significance": rules.SIGNIFICANCE, "resolution": rules.resolution(window),
                  "resolution_gain": rules.RESOLUTION_GAIN, "end_time": end_time, "fit_start": runs.FIT_START,
                  "scan_step": step, "scan_halfwidth": halfwidth, "range_margin": scan.RANGE_MARGIN,
                  "predictor_offset": scan.PREDICTOR_OFFSET, "safety_factor": plan["safety_factor"],
                  "mesh": plan["mesh"], "fine_mesh": plan["fine"],
                  "numerical_damping_beta": {k: d.beta for k, d in plan["damping"].items()}},
        "predictor": {"natural_frequency_hz": model.natural_frequency,
                      "resonance_peaks": [p.to_dict() for p in peaks],
                      "max_sigma": float(np.nanmax(m.sigma)), "max_core_sigma": float(np.nanmax(m.core_sigma))},
        "commands": {"assess": shlex.join(["python", "-m", "fenics_barring", "assess", *(argv or [])]),
                     "runs": batch.commands},
        "wall_s": time.perf_counter() - t_start,
    })
    write_json(out / "assessment.json", result)
    from fenics_barring.assessment import report
    report.write_report(out, result, m, forced)
    log.info("verdict: %s (%s); wrote %s and %s", v, why, out / "assessment.json", out / "report.md")
    return result
