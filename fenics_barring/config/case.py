"""A complete case (:class:`Case`) and reading one: shipped case files, TOML, unknown keys with a
did-you-mean hint, and command-line overrides applied to the raw data before validation."""

import copy
import dataclasses
import difflib
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from fenics_barring.config.sections import SECTIONS, SUBSECTIONS, Contact, Core, Geometry, Imperfection, Load, \
    Material, MatingMaterial, MatingMesh, MatingRoll, MeshSpec, Output, Rotation, Solver
from fenics_barring.config.values import CaseError, _coerce, _fmt, _positive

#: Directory of the case files shipped with the package.
CASES_DIR = Path(__file__).parents[1] / "cases"

#: Keys at the top level of a case file besides the tables.
TOP_LEVEL_KEYS = ("name", "description", "end_time")


@dataclass(frozen=True)
class Case:
    """A complete, validated run description.

    Attributes:
        name: short name, also the default output directory ``results/<name>``.
        description: one line, shown by ``python -m fenics_barring cases``.
        end_time: simulated time, s.
        source: the case file it was read from, if any (not compared, not in :meth:`to_dict`).
        mating_material, mating_mesh: a covered mating roll's ``[mating_roll.material]`` and
            ``[mating_roll.mesh]`` (the defaults when not given); None for a rigid mating roll.
    """

    name: str = "case"
    description: str = ""
    end_time: float = 1.0
    geometry: Geometry = field(default_factory=Geometry)
    mesh: MeshSpec = field(default_factory=MeshSpec)
    material: Material = field(default_factory=Material)
    core: Core = field(default_factory=Core)
    load: Load = field(default_factory=Load)
    rotation: Rotation = field(default_factory=Rotation)
    contact: Contact = field(default_factory=Contact)
    mating_roll: MatingRoll = field(default_factory=MatingRoll)
    solver: Solver = field(default_factory=Solver)
    output: Output = field(default_factory=Output)
    imperfection: Imperfection = field(default_factory=Imperfection)
    mating_material: MatingMaterial | None = None
    mating_mesh: MatingMesh | None = None
    source: Path | None = field(default=None, compare=False)

    def __post_init__(self):
        for name in TOP_LEVEL_KEYS:
            object.__setattr__(self, name, _coerce(name, getattr(self, name), self.__dataclass_fields__[name].type))
        if not self.name or self.name in (".", "..") or re.search(r"[/\\\s]", self.name):
            raise CaseError(f"name = {_fmt(self.name)} must be a non-empty name without '/', '\\' or spaces")
        if "\n" in self.description:
            raise CaseError("description must be a single line")
        _positive("end_time", self.end_time)
        for size in ("size_outer", "size_inner"):
            value = getattr(self.mesh, size)
            if value is not None and value > self.geometry.thickness:
                raise CaseError(f"mesh.{size} = {_fmt(value)} must not exceed "
                                f"geometry.thickness = {_fmt(self.geometry.thickness)}")
        self._mating_radius()
        self._mating_cover()
        self.imperfection.check_geometry(self.geometry)
        cover_mass = self.material.density * self.geometry.cover_area * self.geometry.width
        if self.core.total_mass <= cover_mass:
            raise CaseError(f"core.total_mass = {_fmt(self.core.total_mass)} must exceed the cover's mass "
                            f"{cover_mass:.4g} kg (material.density x cover area x geometry.width)")

    def _mating_radius(self):
        """``mating_roll.radius`` given: it is the geometry's ``lower_radius`` (the older key), which must agree."""
        radius = self.mating_roll.radius
        if radius is None or radius == self.geometry.lower_radius:
            return
        if self.geometry.lower_radius != Geometry.lower_radius:
            raise CaseError(f"mating_roll.radius = {_fmt(radius)} and geometry.lower_radius = "
                            f"{_fmt(self.geometry.lower_radius)} differ: give the mating roll's radius once")
        object.__setattr__(self, "geometry", dataclasses.replace(self.geometry, lower_radius=radius))

    def _mating_cover(self):
        """A covered mating roll: its inner radius below its radius, its mesh sizes within its thickness, its
        tables filled with the defaults; a rigid one has neither table."""
        mr = self.mating_roll
        if not mr.covered:
            for name, table in (("mating_material", "material"), ("mating_mesh", "mesh")):
                if getattr(self, name) is not None:
                    raise CaseError(f"[mating_roll.{table}] needs mating_roll.inner_radius "
                                    "(a rigid mating roll has no cover)")
            return
        radius = self.geometry.lower_radius
        if not mr.inner_radius < radius:
            raise CaseError(f"mating_roll.inner_radius = {_fmt(mr.inner_radius)} must be < the mating roll's "
                            f"radius {_fmt(radius)}")
        if self.mating_material is None:
            object.__setattr__(self, "mating_material", MatingMaterial())
        if self.mating_mesh is None:
            object.__setattr__(self, "mating_mesh", MatingMesh())
        thickness = radius - mr.inner_radius
        for size in ("size_outer", "size_inner"):
            value = getattr(self.mating_mesh, size)
            if value is not None and value > thickness:
                raise CaseError(f"mating_roll.mesh.{size} = {_fmt(value)} must not exceed the mating roll's cover "
                                f"thickness {thickness:.6g} (radius - inner_radius)")

    def require_rigid_mating_roll(self, what: str) -> None:
        """Raise a one-line :class:`CaseError` if the mating roll has a cover: ``what`` (the explicit model, the
        static nip) runs one cover against a rigid mating roll."""
        if self.mating_roll.covered:
            raise CaseError(f"mating_roll.inner_radius = {_fmt(self.mating_roll.inner_radius)}: {what} runs a rigid "
                            "mating roll only (leave mating_roll.inner_radius unset)")

    def mating_mesh_params(self):
        """The mesher's parameters of a covered mating roll's cover (its radius and thickness, its preset and
        overrides: :meth:`MeshSpec.params`); None for a rigid mating roll."""
        if not self.mating_roll.covered:
            return None
        radius = self.geometry.lower_radius
        ring = dataclasses.replace(self.geometry, outer_radius=radius,
                                   thickness=radius - self.mating_roll.inner_radius)
        return self.mating_mesh.params(ring)

    def mesh_params(self):
        """The mesher's parameters for this case: :meth:`MeshSpec.params` with this geometry."""
        return self.mesh.params(self.geometry)

    def core_per_width(self):
        """The core's lumped quantities per unit axial width: (mass kg/m, stiffness N/m², damping N s/m²).

        This is where the per-unit-width convention is applied. The 2D plane-strain cover
        carries everything per metre of roll width (kg/m, N/m, J/m); the case file gives the
        core's mass (core + cover, the whole roll), its support spring and dashpot and the
        load (:meth:`force_per_width`) for the full width :attr:`Geometry.width`, and these
        two methods divide them by it. Results leave the solver multiplied by the width.
        """
        width = self.geometry.width
        return self.core.total_mass / width, self.core.stiffness / width, self.core.damping / width

    def mating_per_width(self):
        """The mating roll's (mass kg/m, stiffness N/m², damping N s/m²) per unit axial width, as
        :meth:`core_per_width`; ``None`` for a fixed mating roll."""
        mr, width = self.mating_roll, self.geometry.width
        if not mr.sprung:
            return None
        return mr.mass / width, mr.stiffness / width, (mr.damping or 0.0) / width

    def force_per_width(self, t):
        """The load at time ``t`` (s) per unit axial width, N/m (see :meth:`core_per_width`)."""
        return self.load.force_at(t) / self.geometry.width

    def to_dict(self):
        """The case as plain TOML-like data (lists, numbers, strings); :func:`case_from_dict` reads it back.

        A perfect roll (the default ``imperfection``) has no ``imperfection`` table and a fixed mating roll of
        the geometry's radius (the default ``mating_roll``) no ``mating_roll`` table, so that their data compare
        equal to data without the table (checkpoints, output files that carry none).
        """
        data = {name: getattr(self, name) for name in TOP_LEVEL_KEYS}
        defaults = {"imperfection": Imperfection(), "mating_roll": MatingRoll()}
        for section in SECTIONS:
            if section in defaults and getattr(self, section) == defaults[section]:
                continue
            values = dataclasses.asdict(getattr(self, section))
            data[section] = {key: _plain(v) for key, v in values.items() if v is not None}
        if self.mating_roll.covered:
            for name, table in (("mating_material", "material"), ("mating_mesh", "mesh")):
                values = dataclasses.asdict(getattr(self, name))
                data["mating_roll"][table] = {key: _plain(v) for key, v in values.items() if v is not None}
        return data


def _plain(value):
    """Tuples (nested too) as lists, for TOML-like data."""
    return [_plain(v) for v in value] if isinstance(value, tuple) else value


# --- reading ------------------------------------------------------------------------------


def _unknown_key(key, allowed, where, prefix=""):
    """The error for ``prefix + key`` not in ``allowed`` (keys of one table, ``prefix`` its dotted name)."""
    close = difflib.get_close_matches(key, list(allowed), n=1)
    hint = f"did you mean '{prefix}{close[0]}'?" if close else "allowed: " + ", ".join(allowed)
    return CaseError(f"unknown key '{prefix}{key}' {where} ({hint})")


def _check_keys(data, where):
    """Reject keys that are not in the schema, with a did-you-mean hint; ``where`` ends the message."""
    for key, value in data.items():
        if key not in TOP_LEVEL_KEYS and key not in SECTIONS:
            raise _unknown_key(key, (*TOP_LEVEL_KEYS, *SECTIONS), where)
        if key in SECTIONS:
            if not isinstance(value, dict):
                raise CaseError(f"{key} = {_fmt(value)} must be a table ([{key}])")
            allowed = [f.name for f in dataclasses.fields(SECTIONS[key])]
            inner = SUBSECTIONS.get(key, {})
            for sub in value:
                if sub in inner:
                    if not isinstance(value[sub], dict):
                        raise CaseError(f"{key}.{sub} = {_fmt(value[sub])} must be a table ([{key}.{sub}])")
                    fields = [f.name for f in dataclasses.fields(inner[sub])]
                    for name in value[sub]:
                        if name not in fields:
                            raise _unknown_key(name, fields, where, prefix=f"{key}.{sub}.")
                elif sub not in allowed:
                    raise _unknown_key(sub, [*allowed, *inner], where, prefix=f"{key}.")


def case_from_dict(data, source=None):
    """Build a validated :class:`Case` from TOML data (a dict of dicts).

    Args:
        data: the parsed case file; missing keys take their defaults, ``name`` that of
            the file's stem.
        source: the file it came from, named in error messages.

    Raises:
        CaseError: for an unknown key or an invalid value.
    """
    _check_keys(data, f"in case file {_display(source)}" if source else "in case data")
    values = {key: data[key] for key in TOP_LEVEL_KEYS if key in data}
    if source is not None:
        values.setdefault("name", Path(source).stem)
    tables = {name: dict(data.get(name, {})) for name in SECTIONS}
    inner = {f"mating_{sub}": cls(**tables["mating_roll"].pop(sub))
             for sub, cls in SUBSECTIONS["mating_roll"].items() if sub in tables["mating_roll"]}
    sections = {name: cls(**tables[name]) for name, cls in SECTIONS.items()}
    return Case(**values, **sections, **inner, source=source)


def shipped_cases():
    """The case files shipped with the package: {name: path}, sorted by name."""
    return {path.stem: path for path in sorted(CASES_DIR.glob("*.toml"), key=lambda p: p.stem)}


def _display(path):
    """How a case file is named in messages: shipped ones by file name, others as given."""
    path = Path(path)
    return path.name if path.parent == CASES_DIR else str(path)


def _find_case(name_or_path):
    shipped = shipped_cases()
    if isinstance(name_or_path, str) and name_or_path in shipped:
        return shipped[name_or_path]
    path = Path(name_or_path).expanduser()
    if not path.is_file():
        raise CaseError(f"case {str(name_or_path)!r} not found: not a shipped case ({', '.join(shipped)}) nor a file")
    return path


def _read_toml(path):
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise CaseError(f"{_display(path)}: cannot read case file: {err}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        message = str(err)
        match = re.search(r"\s*\(at line (\d+), column (\d+)\)$", message)
        if match:
            line, detail = match[1], f"{message[:match.start()]} (column {match[2]})"
        else:  # "(at end of document)"
            line, detail = len(text.splitlines()) or 1, re.sub(r"\s*\(at end of document\)$", "", message)
        raise CaseError(f"{_display(path)}: invalid TOML at line {line}: {detail}") from None


def _parse_value(text):
    """An override's value: a TOML value if it parses as one, else the text itself as a string."""
    text = text.strip()
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data, overrides):
    """Return a copy of the TOML data ``data`` with ``"section.key=value"`` / ``"key=value"`` overrides.

    Values are TOML values (``0.3``, ``[0, 100]``, ``"medium"``, ``true``); text that is not
    a TOML value is taken as a string, so ``mesh.preset=medium`` works. Overriding
    ``rotation.schedule`` drops the file's ``rotation.times`` and ``rotation.omega``, which
    belong to the file's schedule (set them again after it if the new schedule takes them).

    Raises:
        CaseError: for a malformed override or an unknown key (with a did-you-mean hint).
    """
    data = copy.deepcopy(data)
    parsed = []
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        where = f"in override '{item}'"
        parts = key.split(".")
        nested = len(parts) == 3 and parts[1] in SUBSECTIONS.get(parts[0], {})
        if not sep or not key or (len(parts) > 2 and not nested):
            raise CaseError(f"override '{item}' must have the form section.key=value or key=value")
        if len(parts) == 1:
            if key not in TOP_LEVEL_KEYS:
                if key in SECTIONS:
                    raise CaseError(f"override '{item}': '{key}' is a table; set its keys as {key}.KEY=VALUE")
                raise _unknown_key(key, (*TOP_LEVEL_KEYS, *SECTIONS), where)
        elif nested:
            fields = [f.name for f in dataclasses.fields(SUBSECTIONS[parts[0]][parts[1]])]
            if parts[2] not in fields:
                raise _unknown_key(parts[2], fields, where, prefix=f"{parts[0]}.{parts[1]}.")
        else:
            section, sub = parts
            if section not in SECTIONS:
                raise _unknown_key(section, tuple(SECTIONS), where)
            allowed = [f.name for f in dataclasses.fields(SECTIONS[section])]
            if sub not in allowed:
                raise _unknown_key(sub, allowed, where, prefix=f"{section}.")
        parsed.append((parts, _parse_value(text)))
    if any(parts == ["rotation", "schedule"] for parts, _ in parsed) and isinstance(data.get("rotation"), dict):
        for name in ("times", "omega"):
            data["rotation"].pop(name, None)
    for parts, value in parsed:
        if len(parts) == 1:
            data[parts[0]] = value
        else:
            table = data.setdefault(parts[0], {})
            if not isinstance(table, dict):
                raise CaseError(f"{parts[0]} = {_fmt(table)} must be a table ([{parts[0]}])")
            if len(parts) == 3:
                table = table.setdefault(parts[1], {})
                if not isinstance(table, dict):
                    raise CaseError(f"{'.'.join(parts[:2])} = {_fmt(table)} must be a table "
                                    f"([{'.'.join(parts[:2])}])")
            table[parts[-1]] = value
    return data


def load_case(name_or_path, overrides=()):
    """Read, override and validate a case.

    Args:
        name_or_path: a shipped case name (see :func:`shipped_cases`) or a path to a TOML file.
        overrides: ``"section.key=value"`` strings, see :func:`apply_overrides`.

    Raises:
        CaseError: a one-line message for a missing file, invalid TOML, an unknown key or
            an invalid value.
    """
    path = _find_case(name_or_path)
    data = apply_overrides(_read_toml(path), overrides)
    return case_from_dict(data, source=path)
