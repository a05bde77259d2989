"""Small homogeneous test bodies with the attributes the force paths read from a Cover."""

from types import SimpleNamespace

from fenics_barring import kernels, material
from fenics_barring.forms import Spaces, StrainOperator
from tests.test_material import PAPER_G, PAPER_TAU

E0, NU = 3.5166e9, 0.35


def paper_prony() -> material.Prony:
    """The paper's cover: E0, ν and the 10-term Prony series for shear and bulk alike."""
    return material.Prony(G0=E0 / (2 * (1 + NU)), K0=E0 / (3 * (1 - 2 * NU)), g=PAPER_G, tau_g=PAPER_TAU,
                          k=PAPER_G.copy(), tau_k=PAPER_TAU.copy())


def cover_of(msh, kind: str = "linear", **extra) -> SimpleNamespace:
    """What FastForce and ReferenceForce read from a Cover, for the dolfinx mesh ``msh``."""
    sp = Spaces(msh)
    area = sp.cell_areas()
    B = StrainOperator(sp)
    nodes, geo = kernels.pack_strain_operator(B.indptr, B.indices, B.data, area)
    return SimpleNamespace(spaces=sp, prony=paper_prony(), area=area, kinematics=kind, cell_nodes=nodes,
                           cell_geo=geo, X=sp.node_coordinates(), **extra)
