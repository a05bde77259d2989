"""The compilation of the kernels: numba's decorators and the process-wide LLVM options.

The per-cell formulas of :mod:`~fenics_barring.kernels.forces` (``_strain_at``, ``_terms_at``,
``_short_terms_at``, ``_short_sum_at``, ``_stress_at``, ``_pk1_green``) are inlined into the loops over a
block of cells by numba (``inline="always"``); the loops themselves are functions compiled on their own,
their switches (kinematics, advance, the short group) literal arguments (``numba.literally``: one compiled
loop per value, the branch gone). numba's inliner copies a callee's IR statement by statement together with
its whole variable scope, so its cost grows with the square of the callee's size: inlining the loops
too (they inline the formulas) makes one specialisation of :func:`~fenics_barring.kernels.cover_forces` take
228 s to compile, all but 2 s of it in that copy (45 s without; docs/performance.md).

Floating point: strict everywhere (no fast-math licence, not even FMA contraction). numba
0.56 contracts differently in the code it compiles in-process and in the code it loads from
its cache, so with contraction a run that compiled the kernels and its restart (which loads
them) differ at round-off, and the restart is no longer bit for bit; contraction bought no
measurable speed (paper mesh, 2 ranks, same-run bench).

numba's cache is per source file and is refreshed when that file changes, not when a compiled function
it calls in another file does: a compiled kernel and the compiled kernels it calls are in one module.
"""

import llvmlite.binding
import numba


def _allow_runtime_alias_checks(n: int = 1024) -> None:
    """Let LLVM's loop vectoriser guard a loop over many arrays (or rows of one) by runtime overlap checks.

    numba does not tell LLVM that distinct arrays (or rows of one 2-D array) do not overlap, so a
    loop over many state rows is vectorised only behind runtime checks that its accesses do not
    overlap; LLVM gives up above 8 of them by default (128 at most), which leaves the loops of
    :func:`cover_forces` and :func:`slow_update` scalar. The checks are run once per loop entry
    (a block of cells) and fall back to the scalar loop if the rows do overlap, so raising the
    limit changes speed, never results. Process-wide LLVM options, set once, before the first
    compilation (compiled code in numba's cache keeps the vectorisation it was built with).
    """
    for option in (f"-runtime-memory-check-threshold={n}", f"-memory-check-merge-threshold={n}",
                   f"-pragma-vectorize-memory-check-threshold={n}"):
        llvmlite.binding.set_option("fenics_barring", option)


_allow_runtime_alias_checks()

_jit = numba.njit(cache=True, fastmath=False, nogil=True)

#: the cell kernels: strict floating point, numpy's error model (a zero division gives inf, unchecked)
_jit_cells = numba.njit(cache=True, fastmath=False, error_model="numpy", nogil=True)

_THIRD = 1.0 / 3.0
