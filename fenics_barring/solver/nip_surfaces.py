"""A cover's outer surface as the nip between two covered rolls sees it, the same on every MPI rank
(:class:`NipSurface`): the surface nodes near the other roll gathered from the ranks that own them, in the
surface's order, and the corrections handed back to every rank that holds them (owner and ghosts).

The surface's order is that of the nodes' reference angle (ties by global index), fixed at start-up from the
owned nodes of every rank, so the gathered nodes, and the correction computed from them
(:mod:`fenics_barring.surface_contact`), are the same whatever the partition; only the predicted positions
carry the round-off of the partition's force assembly."""

from __future__ import annotations

import numpy as np
from mpi4py import MPI


class NipSurface:
    """One cover's outer surface on every rank.

    Args:
        cover: the :class:`fenics_barring.solver.Cover`.
    """

    def __init__(self, cover, comm: MPI.Comm):
        self.comm = comm
        sp = cover.spaces
        outer = np.flatnonzero(cover.is_outer).astype(np.int64)
        gid = sp.V.dofmap.index_map.local_to_global(outer.astype(np.int32)).astype(np.int64)
        own = outer < sp.n_owned
        angle = np.arctan2(cover.X[outer, 1], cover.X[outer, 0])
        parts = comm.allgather((gid[own], angle[own])) if comm.size > 1 else [(gid[own], angle[own])]
        all_gid = np.concatenate([p[0] for p in parts])
        all_angle = np.concatenate([p[1] for p in parts])
        ring_gid = all_gid[np.lexsort((all_gid, all_angle))]
        #: the number of nodes on the surface (all ranks)
        self.size = int(ring_gid.size)
        lookup = np.argsort(ring_gid)
        #: the local outer nodes (owned, then by local index) and their places in the surface's order
        self.local = outer
        self.place = lookup[np.searchsorted(ring_gid[lookup], gid)]
        self.owned = own

    def gather(self, x: np.ndarray, mass: np.ndarray, centre: np.ndarray, reach: float):
        """The surface nodes within ``reach`` (m) of the lab point ``centre``, from every rank, in the surface's order
        as one run that does not wrap (it starts after the largest gap in the places).

        Args:
            x: (n_local, 2) lab positions (m); mass: (n_local,) lumped masses (kg/m).
        Returns:
            (places (k,), positions (k, 2), masses (k,)), the same on every rank.
        """
        q = x[self.local] - centre
        near = self.owned & (np.einsum("ij,ij->i", q, q) < reach * reach)
        nodes = self.local[near]
        mine = (self.place[near], x[nodes], mass[nodes])
        parts = self.comm.allgather(mine) if self.comm.size > 1 else [mine]
        places = np.concatenate([p[0] for p in parts])
        pos = np.concatenate([p[1] for p in parts]).reshape(-1, 2)
        masses = np.concatenate([p[2] for p in parts])
        order = np.argsort(places)
        ranked = places[order]
        if ranked.size > 1:
            gaps = np.diff(np.concatenate([ranked, [ranked[0] + self.size]]))
            order = np.roll(order, -((int(np.argmax(gaps)) + 1) % ranked.size))
        return places[order], pos[order], masses[order]

    def scatter(self, places: np.ndarray, d: np.ndarray, n_local: int) -> np.ndarray:
        """(n_local, 2) corrections of this rank's nodes (owned and ghosts) from the gathered nodes' corrections
        ``d`` (k, 2) at the surface places ``places`` (k,); 0 elsewhere."""
        out = np.zeros((n_local, 2))
        if places.size:
            sorter = np.argsort(places)
            k = np.searchsorted(places[sorter], self.place).clip(0, places.size - 1)
            hit = places[sorter][k] == self.place
            out[self.local[hit]] = d[sorter[k[hit]]]
        return out

