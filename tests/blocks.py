"""Small homogeneous test bodies with the attributes the force paths read from a Cover."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from fenics_barring import config, kernels, material, numerical_damping
from fenics_barring.forms import Spaces, StrainOperator
from tests.test_material import PAPER_G, PAPER_TAU

E0, NU = 3.5166e9, 0.35
#: the paper's scaled cover density, kg/m³ (docs/model.md, "The system")
DENSITY = 9000.0


def paper_prony() -> material.Prony:
    """The paper's cover: E0, ν and the 10-term Prony series for shear and bulk alike."""
    return material.Prony(G0=E0 / (2 * (1 + NU)), K0=E0 / (3 * (1 - 2 * NU)), g=PAPER_G, tau_g=PAPER_TAU,
                          k=PAPER_G.copy(), tau_k=PAPER_TAU.copy())


def cover_of(msh, kind: str = "linear", **extra) -> SimpleNamespace:
    """What FastForce and ReferenceForce read from a Cover, for the dolfinx mesh ``msh``: the paper's
    cover without numerical damping (``extra`` overrides or adds attributes)."""
    sp = Spaces(msh)
    area = sp.cell_areas()
    B = StrainOperator(sp)
    nodes, geo = kernels.pack_strain_operator(B.indptr, B.indices, B.data, area)
    prony = paper_prony()
    attrs = dict(spaces=sp, prony=prony, area=area, kinematics=kind, cell_nodes=nodes, cell_geo=geo,
                 X=sp.node_coordinates(), damped=False, bulk_viscosity=(0.0, 0.0), stiffness_damping=0.0,
                 char_length=numerical_damping.characteristic_length(geo),
                 c_d=material.dilatational_speed(prony.G0, prony.K0, DENSITY),
                 material=SimpleNamespace(density=DENSITY))
    attrs.update(extra)
    return SimpleNamespace(**attrs)


def elastic_free_vibration(dt: float, steps: int = 600, sets=()):
    """(largest |u| (m), Cover) after ``steps`` central-difference steps of ``dt`` (s) of the elastic cover on the
    coarse mesh (the default case with ``sets`` overrides), from a 1 nm random start, tied nodes fixed: a step
    above the stable bound grows the highest mode by orders of magnitude, one below it keeps |u| at ~1e-9 m."""
    from fenics_barring.solver import Cover, FastForce, MaterialState
    case = config.load_case("default", ["mesh.preset=coarse", "material.g=[]", "material.k=[]", "material.tau=[]",
                                        *sets])
    cv = Cover(case)
    force = FastForce(cv)
    state = MaterialState.zeros(cv.n_cells, cv.prony)
    u = np.random.default_rng(11).normal(scale=1e-9, size=(cv.spaces.n_local, 2))
    u[cv.tied] = 0.0
    v = np.zeros_like(u)
    m = cv.mass[:, None]
    for _ in range(steps):
        f, _ = force(u.ravel(), state, dt)
        v -= dt * f.reshape(-1, 2) / m
        v[cv.tied] = 0.0
        u += dt * v
    return np.abs(u).max(), cv


def stepping(run: Path) -> bool:
    """Whether the run directory ``run`` is in its time loop: past the model build (its log's step line), not
    finished."""
    log = run / "run.log"
    return not (run / "summary.json").exists() and log.exists() and "stable step L_min" in log.read_text()
