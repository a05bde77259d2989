"""``assess`` with both rolls covered: each cover's memory returns to the nip after its own roll's revolution, so a
mode of f Hz has the upper cover's bands N ω = 2π f and the mating cover's M ω_l = 2π f, ω_l = ω R_u/R_l (rolling
without slip). Checked here: the two families' bands against that closed form, each speed classed in the nearest
band of either family with its roll; the whole command on a small pair (the two-cover predictor on the round coarse
meshes of both covers, the explicit runs replaced by records of known rate, as tests/test_assess.py's pipeline
test), its verdict and report naming both rolls; bad input, one line.

The pair: the upper roll R_u = 0.1 m with a 5-mm paper cover, 500 kg on 2e8 N/m, on a fixed mating roll R_l = 0.12 m
with a 5-mm paper cover, 50 kN, 100 rad/s, both meshes round (64 sectors, coarse)."""

import json
import math

import numpy as np
import pytest

from fenics_barring import cli
from fenics_barring.assessment import scan
from tests.test_assess import F_TRUE, SIGMA_IN, SIGMA_OUT, _synthetic_execute, _true_sigma

R_U, R_L = 0.1, 0.12
PAIR = [f"geometry.outer_radius={R_U}", "geometry.thickness=0.005", "core.total_mass=500", "core.stiffness=2e8",
        "core.damping=100", "mesh.preset=coarse", "mesh.sectors=64", "load.force=50e3",
        f"mating_roll.radius={R_L}", f"mating_roll.inner_radius={R_L - 0.005}", "mating_roll.mesh.preset=coarse",
        "mating_roll.mesh.sectors=64", "imperfection.cover_harmonics=[]", "rotation.schedule=constant",
        "rotation.omega=100.0"]
#: the assessed range (rad/s) and the scan's half-width: at the records' f = F_TRUE the bands within the range ± 3 %
#: are M = 16 (97.21 rad/s) and M = 15 (103.69) of the mating cover and N = 13 (99.71) of the upper cover
LO, HI, HALFWIDTH = 97.0, 103.0, 1.0
#: the records grow only here (rad/s): around the mating cover's band M = 15
WINDOW = (103.2, 104.2)


def _family(f, q, lo, hi):
    """{number: speed} of the bands of a cover turning at q ω whose speed lies in [lo, hi] ± 3 %: the speeds ω at
    which the number times the cover's rotation frequency q ω/2π is f (Hz)."""
    out = {}
    for n in range(1, 1000):
        w = 2 * math.pi * f / (n * q)
        if lo * (1 - scan.RANGE_MARGIN) <= w <= hi * (1 + scan.RANGE_MARGIN):
            out[n] = w
    return out


def test_the_bands_of_two_covers_are_named_by_the_roll_they_come_from():
    """A mode of 200 Hz, the mating roll turning at ω_l = 0.43 ω: the upper cover's bands ω_N = 2π 200/N and the
    mating cover's ω_M = 2π 200/(0.43 M) over 120–170 rad/s ± 3 %, each speed classed in the band whose speed is
    nearest, with its roll."""
    bands = scan.cover_bands([{"name": "core", "f": 200.0}], 0.43, 120.0, 170.0, halfwidth=1.0)
    upper = {b["N"]: b["omega_N"] for b in bands if b["memory"] == "upper"}
    mating = {b["N"]: b["omega_N"] for b in bands if b["memory"] == "mating"}
    assert upper.keys() == _family(200.0, 1.0, 120.0, 170.0).keys() == {8, 9, 10}
    assert mating.keys() == _family(200.0, 0.43, 120.0, 170.0).keys() and len(mating) == 9
    for q, family in ((1.0, upper), (0.43, mating)):   # the number times the cover's rotation frequency is f
        for n, w in family.items():
            assert n * q * w / (2 * math.pi) == pytest.approx(200.0, rel=1e-12)
    at = {r["omega"]: r for r in scan.speeds(bands, [], 140.0, 120.0, 170.0, step=0.5)}
    for w, r in at.items():   # the nearest band of either family, by its closed-form speed
        near = min([(abs(v - w), n, "upper") for n, v in upper.items()] +
                   [(abs(v - w), n, "mating") for n, v in mating.items()])
        assert (r["N"], r["memory"]) == near[1:]
    assert (at[146.0]["N"], at[146.0]["memory"]) == (20, "mating")   # ω_M=20 = 146.12, ω_N=8 = 157.08
    assert "M = 20 of the mating roll's cover" in at[146.0]["reason"]
    assert scan.band_key(at[146.0]) == (20, "core", "mating")


def test_each_pair_mode_of_two_covers_is_classed_in_its_own_nearest_band():
    """A sprung mating roll with both rolls covered: modes of 160 and 265 Hz, ω_l = 0.8 ω. Each speed has a row per
    mode, in that mode's nearest band of either cover, with that band's roll."""
    from fenics_barring.assessment import command
    modes = [{"name": "core", "f": 160.0}, {"name": "mating", "f": 265.0}]
    bands = scan.cover_bands(modes, 0.8, 135.0, 145.0, halfwidth=0.5)
    rows = command._mode_speeds(scan.speeds(bands, [], 140.0, 135.0, 145.0), bands, modes, pair=True)
    assert len(rows) == 2 * len({r["omega"] for r in rows})
    assert {(r["mode"], r["memory"]) for r in rows} == {(m, c) for m in ("core", "mating") for c in scan.ROLLS}
    for r in rows:
        f, = [md["f"] for md in modes if md["name"] == r["mode"]]
        family = [(abs(w - r["omega"]), n, "upper") for n, w in _family(f, 1.0, 135.0, 145.0).items()] + \
                 [(abs(w - r["omega"]), n, "mating") for n, w in _family(f, 0.8, 135.0, 145.0).items()]
        assert (r["N"], r["memory"]) == min(family)[1:], r


@pytest.fixture(scope="module")
def assessed(tmp_path_factory, nip_cache):
    """The pair's assessment over LO–HI, its explicit runs replaced by kicked records of known σ(ω) at F_TRUE."""
    from fenics_barring import nip
    from fenics_barring.assessment import command, runs
    mp = pytest.MonkeyPatch()
    mp.setattr(runs.Batch, "execute", _synthetic_execute(WINDOW))
    mp.setattr(nip, "cache_dir", lambda: nip_cache)
    out = tmp_path_factory.mktemp("two-covers-assess") / "a"
    try:
        a = command.run_assess("default", PAIR, np.array([LO, 100.0, HI]), out, end_time=0.3, halfwidth=HALFWIDTH)
    finally:
        mp.undo()
    return out, a


@pytest.mark.slow
def test_both_covers_bands_are_scanned_at_their_own_rolls_revolution(assessed):
    """The mating cover's bands lie where M times the mating roll's rotation frequency ω R_u/(2π R_l) is the
    explicit f, the upper cover's where N ω/2π is; every band of either family within the range ± 3 % is there and
    scanned; every speed belongs to its nearest band."""
    out, a = assessed
    f = a["explicit_frequency_hz"]
    assert f == pytest.approx(F_TRUE, abs=0.01)
    assert a["speed_ratio"] == pytest.approx(R_U / R_L, rel=1e-12)
    mating = {b["N"]: b["omega_N"] for b in a["bands"] if b["memory"] == "mating"}
    upper = {b["N"]: b["omega_N"] for b in a["bands"] if b["memory"] == "upper"}
    assert mating.keys() == _family(f, R_U / R_L, LO, HI).keys() == {15, 16}
    assert upper.keys() == _family(f, 1.0, LO, HI).keys() == {13}
    for M, w in mating.items():
        assert M * (w * R_U / R_L) / (2 * math.pi) == pytest.approx(f, rel=1e-12)
    for N, w in upper.items():
        assert N * w / (2 * math.pi) == pytest.approx(f, rel=1e-12)
    for b in a["bands"]:
        assert b["scanned"][0] <= b["omega_N"] - HALFWIDTH + 0.5 and b["scanned"][1] >= b["omega_N"] + HALFWIDTH - 0.5
    centres = [(w, n, "mating") for n, w in mating.items()] + [(w, n, "upper") for n, w in upper.items()]
    for r in a["speeds"]:
        assert (r["N"], r["memory"]) == min(centres, key=lambda c: abs(c[0] - r["omega"]))[1:]


@pytest.mark.slow
def test_the_verdict_of_two_covers_names_the_roll_whose_band_grows(assessed):
    """The records grow only near the mating cover's band M = 15: those speeds grow, every other decays, the
    verdict bars in "band M = 15 of the mating roll's cover"; the mesh check ran both covers on the medium mesh."""
    out, a = assessed
    for r in a["speeds"]:
        assert abs(r["sigma"] - _true_sigma(r["omega"], WINDOW)) < max(2 * r["sigma_err"], 0.05), r
        assert r["class"] == ("grows" if _true_sigma(r["omega"], WINDOW) > 0 else "decays"), r
    grows = [r for r in a["speeds"] if r["class"] == "grows"]
    assert grows and all((r["N"], r["memory"]) == (15, "mating") for r in grows)
    assert a["verdict"] == "bars" and "band M = 15 of the mating roll's cover" in a["verdict_reason"]
    top = {(b["N"], b["memory"]): b["largest_sigma"] for b in a["bands"]}
    assert top[(15, "mating")] == pytest.approx(SIGMA_IN, abs=0.05)
    assert top[(13, "upper")] == pytest.approx(SIGMA_OUT, abs=0.05)
    assert top[(16, "mating")] == pytest.approx(SIGMA_OUT, abs=0.05)
    medium = [c for name, c in a["commands"]["runs"].items() if name.startswith("medium-")]
    assert medium and all("mating_roll.mesh.preset=medium" in c for c in medium)
    for key in ("temperature", "loss"):
        assert a["margins"][key]["statement"].startswith("not computed for two covered rolls")
    assert a["forced_response"]["statement"].startswith("not computed for two covered rolls")


@pytest.mark.slow
def test_the_report_of_two_covers_lists_each_rolls_bands(assessed):
    """report.md names both rolls: the band table lists the upper roll's cover's bands, then the mating roll's, in
    speed order within each; each speed's row names its band and roll."""
    out, a = assessed
    report = (out / "report.md").read_text()
    assert report.splitlines()[2].startswith("**This roll bars**")
    rows = [line for line in report.splitlines() if line.startswith("| N = ") or line.startswith("| M = ")]
    assert [row.split(" |")[0] for row in rows] == ["| N = 13 of the upper roll's cover",
                                                    "| M = 16 of the mating roll's cover",
                                                    "| M = 15 of the mating roll's cover"]
    assert f"ω_l = {R_U / R_L:.4g} ω" in report
    speed_rows = [line for line in report.splitlines() if line.startswith("| 103.50 |")]
    assert len(speed_rows) == 1 and "| M = 15 of the mating roll's cover |" in speed_rows[0]
    assert json.loads((out / "assessment.json").read_text())["verdict"] == "bars"
    assert (out / "assessment.png").stat().st_size > 0


@pytest.mark.parametrize("extra, field", [
    ([f"mating_roll.inner_radius={R_L + 0.001}"], "mating_roll.inner_radius"),
    (["mating_roll.speed_ratio=-1"], "mating_roll.speed_ratio"),
])
def test_bad_two_cover_input_is_one_line_and_nothing_written(tmp_path, capsys, monkeypatch, extra, field):
    """Refused before any run (a run would fail the test at once) or file."""
    from fenics_barring.assessment import runs

    def no_run(*args):
        raise AssertionError("bad input reached the explicit runs")
    monkeypatch.setattr(runs.Batch, "execute", no_run)
    out = tmp_path / "out"
    sets = [x for item in [*PAIR, *extra] for x in ("--set", item)]
    assert cli.main(["assess", "--case", "default", *sets, "--omega", "97:103:3", "--out", str(out)]) == \
        cli.EXIT_INPUT_ERROR
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err and err.startswith("error:"), err
    assert not out.exists()


def test_the_figure_draws_the_maps_bands_only():
    """The figure's bands are the map's, N = round(Im s/ω) ≤ its largest: an upper cover's band N = 9 is drawn, a
    mating cover's M = 15 is not one of them, nor is a band beyond the map (an explicit mode far above the
    predictor's)."""
    from types import SimpleNamespace
    from fenics_barring.assessment import report
    m = SimpleNamespace(orders=np.arange(1, 21), core_polygon=np.array([9, 10]))
    rows = [{"N": 9, "memory": "upper"}, {"N": 15, "memory": "mating"}, {"N": 226}, {"N": None}]
    assert report._bands_shown(m, rows) == [9, 10]
