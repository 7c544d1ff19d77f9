"""The scene: every input of the spacer model, validated once, frozen.

Keys are the dotted names of docs/model.md §9 (SI units).  A scene is built from a
bundle preset (``twin``, ``triple``, ``quad``), changed by key with
:meth:`Scene.with_`, or loaded from a TOML scenario file whose tables are the
key groups::

    bundle = "quad"
    [ice]
    thickness = 0.030

The keys themselves are declared in :mod:`reference.parameters`; the rules that read several
keys at once (a catalogue conductor, the bare state) in :mod:`reference.line_inputs`.

A value may carry a unit where a user types it (``thickness = "25 mm"``,
``--set span.length=0.4km``): it is converted to the key's SI unit on entry
(:mod:`reference.units`).  ``conductor.name`` picks a catalogue conductor
(:mod:`reference.conductors`); the bare state is exactly one of ``span.bare_sag``,
``span.bare_tension`` and ``span.bare_tension_rts``.

Every rule failure raises :class:`SceneError`, whose message names the key,
the value and the rule (with a "did you mean" for near-miss keys, and for a
value outside its plausible range that a unit slip would explain).
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from reference import conductors, units
from reference.common import short_repr
from reference.parameters import (BARE_STATE_KEYS, BUNDLES, BY_KEY, DEFAULT_CONDUCTOR,
                                  DEFAULT_SHEDDING, FIT_RANGE_NAMES, GROUPS, KEYS,
                                  OPTIONAL_KEYS, Parameter, PARAMETERS, POSITION_GRID_TOLERANCE,
                                  SceneError)
# bare_tension and ice_thickness_from_mm are part of the scene's public face (lumping and the CLI
# import them from here); the rules themselves live in reference.line_inputs.
from reference.line_inputs import (bare_state_key, bare_tension, check_bare_state,  # noqa: F401
                                   conductor_defaults, ice_thickness_from_mm)


MAX_INTEGER_BITS = 53
"""Largest integer a scene value may be [bits]: every integer a float holds exactly (9e15)."""


def _unknown_key_message(key: str, where: str = "key") -> str:
    close = difflib.get_close_matches(key, KEYS, n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else f"; valid keys: {', '.join(KEYS)}"
    return f"unknown {where} '{key}'{hint}"


def _coerce(param: Parameter, value: Any) -> Any:
    """Return ``value`` cleaned to the parameter's type, or raise SceneError."""
    key = param.key
    for item in value if isinstance(value, (list, tuple)) else (value,):
        # A 400-digit literal would overflow float(), a 5000-digit one even repr().
        if isinstance(item, int) and item.bit_length() > MAX_INTEGER_BITS:
            raise SceneError(f"{key} = {short_repr(item)}: too large a number for any key")
    if value is None and key in OPTIONAL_KEYS and key not in BARE_STATE_KEYS:
        return None  # a design check not given, or a frame constant to derive
    if param.key == "model.fit_half_range" and isinstance(value, str):
        if value in FIT_RANGE_NAMES:
            return value
        try:                        # "2 m" is a length; anything else a misspelt name
            return _quantity(param, value)
        except SceneError:
            raise SceneError(f"{key} = {value!r}: {param.rule}") from None
    if param.kind is str:
        if not isinstance(value, str):
            raise SceneError(f"{key} = {value!r}: must be a string ({param.rule})")
        return value
    if param.kind is tuple:
        return _coerce_fractions(param, value)
    if isinstance(value, bool):
        raise SceneError(f"{key} = {value!r}: must be a number, not a boolean")
    if param.kind is int:
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if not isinstance(value, int):
            raise SceneError(f"{key} = {value!r}: {param.rule}")
        return value
    if isinstance(value, str):  # "25 mm" in a scenario file
        value = _quantity(param, value)
    if not isinstance(value, (int, float)):
        raise SceneError(f"{key} = {value!r}: must be a number [{param.unit}]")
    value = float(value)
    if not math.isfinite(value):
        raise SceneError(f"{key} = {value!r}: must be finite")
    return value


def _quantity(param: Parameter, text: str) -> float:
    """A typed number with an optional unit, in the key's SI unit (see reference.units)."""
    try:
        return units.to_si(param.key, text, param.unit)
    except units.UnitError as exc:
        raise SceneError(str(exc)) from None


def _check_value(param: Parameter, value: Any) -> None:
    """The key's own rule, then its plausible range; a unit slip gets a "did you mean"."""
    if value is None and param.key in OPTIONAL_KEYS:
        return
    numeric = param.kind is float and isinstance(value, float)
    if not param.check(value):
        hint = param.slip_hint(value) if numeric else ""
        raise SceneError(f"{param.key} = {value!r}: {param.rule}{hint}")
    if numeric and param.plausible is not None:
        low, high = param.plausible
        if not low <= value <= high:
            raise SceneError(f"{param.key} = {value!r} {param.unit}: must be in [{low:g}, {high:g}] "
                             f"{param.unit} (plausible range){param.slip_hint(value)}")


def _coerce_fractions(param: Parameter, value: Any) -> tuple[float, ...]:
    """A list of numbers (TOML array, JSON list, tuple) or one number -> sorted tuple of floats.

    Sorted, so that the order the stations are given in names no different scene (and the
    store's hash does not see it); a lone number is a one-element list, so a sweep can vary it.
    """
    key = param.key
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    for item in items:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise SceneError(f"{key} = {value!r}: must be a list of numbers [{param.unit}]")
        if not math.isfinite(item):
            raise SceneError(f"{key} = {value!r}: must be finite")
    return tuple(sorted(float(item) for item in items))


def parse_value(key: str, text: str) -> Any:
    """Parse a ``--set KEY=VALUE`` string into the key's type.

    Parameters
    ----------
    key : str
        Dotted key (must exist).
    text : str
        The value as typed on the command line.

    Returns
    -------
    object
        ``float``, ``int``, ``str`` or tuple of floats (``V1,V2,...``) as the key needs;
        validated later by :class:`Scene`.
    """
    param = BY_KEY.get(key)
    if param is None:
        raise SceneError(_unknown_key_message(key))
    if param.kind is str or (key == "model.fit_half_range" and text.strip() in FIT_RANGE_NAMES):
        return text.strip()
    if param.kind is tuple:
        try:
            return tuple(float(item) for item in text.split(","))
        except ValueError:
            raise SceneError(f"{key} = {text!r}: must be numbers separated by commas, "
                             f"e.g. 0.25,0.5,0.75") from None
    if param.kind is float:
        return _quantity(param, text)
    try:
        number = float(text)
    except ValueError:
        raise SceneError(f"{key} = {text!r}: must be a number [{param.unit}]") from None
    if param.kind is int:
        if not number.is_integer():
            raise SceneError(f"{key} = {text!r}: {param.rule}")
        return int(number)
    return number


@dataclass(frozen=True)
class Scene:
    """All inputs of one spacer scenario, validated and immutable.

    Parameters
    ----------
    bundle : {"twin", "triple", "quad"}
        Bundle type, fixing n = 2, 3, 4 subconductors.
    values : mapping of str to object
        Dotted key -> value; missing keys take the defaults of docs/model.md §9.

    Raises
    ------
    SceneError
        On an unknown bundle or key, a wrong type or a broken rule.
    """

    bundle: str
    values: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.bundle not in BUNDLES:
            raise SceneError(
                f"bundle = {self.bundle!r}: must be one of {', '.join(BUNDLES)}")
        for key in self.values:
            if key not in BY_KEY:
                raise SceneError(_unknown_key_message(key))
        name, from_catalogue = conductor_defaults(self.values)
        bare_key = bare_state_key(self.values)
        clean: dict[str, Any] = {}
        for param in PARAMETERS:
            raw = self.values.get(param.key, from_catalogue.get(param.key, param.default))
            if param.key == "ice.shedding_subconductor" and raw is None:
                raw = DEFAULT_SHEDDING[self.bundle]
            if param.key == "shedding.span" and raw is None:
                raw = (clean["section.spans"] + 1) // 2  # the middle span (docs/model.md §16)
            if param.key == "conductor.name":
                raw = name
            if param.key in BARE_STATE_KEYS and param.key != bare_key:
                clean[param.key] = None  # the bare state is given by another key
                continue
            value = _coerce(param, raw)
            _check_value(param, value)
            clean[param.key] = value
        self._check_relations(clean)
        object.__setattr__(self, "values", MappingProxyType(clean))

    def _check_relations(self, v: Mapping[str, Any]) -> None:
        n = BUNDLES[self.bundle]
        k = v["ice.shedding_subconductor"]
        if not 1 <= k <= n:
            raise SceneError(
                f"ice.shedding_subconductor = {k}: must be an integer in 1..{n} for a {self.bundle}")
        check_bare_state(v)
        if v["spacer.critical_elongation"] >= v["spacer.length"]:
            raise SceneError(
                f"spacer.critical_elongation = {v['spacer.critical_elongation']!r}: must be < "
                f"spacer.length = {v['spacer.length']:g} m")
        self._check_span_relations(v)
        self._check_section_relations(v)
        self._check_reading_relations(v)
        if v["shedding.mode"] == "propagating" and v["model.formulation"] != "span":
            raise SceneError(
                f"shedding.mode = 'propagating': needs model.formulation = 'span', not "
                f"{v['model.formulation']!r} (the lumped model has one mass per conductor and "
                f"cannot express a wave along the span, docs/model.md §16)")

    @staticmethod
    def _check_span_relations(v: Mapping[str, Any]) -> None:
        """Every spacer station on a free node of the chain: s N an integer in 1..N-1 (§13)."""
        segments, positions = v["span.segments"], v["spacer.positions"]
        if len(positions) > segments - 1:
            raise SceneError(
                f"spacer.positions = {positions!r}: {len(positions)} spacers need at least "
                f"{len(positions) + 1} links, span.segments = {segments} gives {segments - 1} "
                f"free nodes")
        for s in positions:
            if abs(s * segments - round(s * segments)) > POSITION_GRID_TOLERANCE:
                raise SceneError(
                    f"spacer.positions = {positions!r}: {s:g} is not on the node grid of "
                    f"span.segments = {segments} (s N must be an integer; nodes at multiples "
                    f"of {1 / segments:g})")

    @staticmethod
    def _check_reading_relations(v: Mapping[str, Any]) -> None:
        """Alternative readings only where the model they amend is the one in use."""
        if v["model.transverse_law"] == "exact" and v["model.formulation"] == "span":
            raise SceneError(
                "model.transverse_law = 'exact': needs model.formulation = 'lumped', not 'span' "
                "(the span's chain has its own transverse stiffness from its geometry, so the key "
                "applies to the lumped formulation, docs/model.md §4)")
        if v["spacer.diagonal_constants"] != "spacer-length" and v["spacer.model"] != "bars":
            raise SceneError(
                f"spacer.diagonal_constants = {v['spacer.diagonal_constants']!r}: needs "
                f"spacer.model = 'bars', not {v['spacer.model']!r} (the frame has no members, "
                f"docs/model.md §15)")
        if v["model.ice_stiffness"] == "composite":
            if v["model.formulation"] != "lumped":
                raise SceneError(
                    f"model.ice_stiffness = 'composite': needs model.formulation = 'lumped', not "
                    f"{v['model.formulation']!r} (a chain's links would need the ice's own "
                    f"stress-free length, and a shed would change their law, docs/model.md §2)")
            if v["model.cable_law"] == "catenary":
                raise SceneError(
                    "model.ice_stiffness = 'composite': needs the parabolic statics "
                    "(model.cable_law = 'polynomial' or 'exact'), not 'catenary' (the catenary's "
                    "unstretched length is the bare conductor's; the ice's would be another, "
                    "docs/model.md §2)")

    @staticmethod
    def _check_section_relations(v: Mapping[str, Any]) -> None:
        """A shedding span of the section; several spans only on strings (docs/model.md §16)."""
        spans, shed = v["section.spans"], v["shedding.span"]
        if not 1 <= shed <= spans:
            raise SceneError(f"shedding.span = {shed}: must be an integer in 1..section.spans = "
                             f"{spans}")
        if spans > 1 and v["section.insulator_length"] == 0.0:
            raise SceneError(
                f"section.spans = {spans} with section.insulator_length = 0: fixed supports "
                f"decouple the spans, so the other spans never move; use section.spans = 1 "
                f"(the same motion) or strings longer than 0 m")
        if spans > 1 and v["model.formulation"] != "span":
            raise SceneError(f"section.spans = {spans}: needs model.formulation = 'span' (the "
                             f"lumped model is one span, docs/model.md §16)")

    @property
    def n(self) -> int:
        """Number of subconductors."""
        return BUNDLES[self.bundle]

    def __getitem__(self, key: str) -> Any:
        try:
            return self.values[key]
        except KeyError:
            raise SceneError(_unknown_key_message(key)) from None

    def with_(self, changes: Mapping[str, Any] | None = None, /, **kwargs: Any) -> "Scene":
        """Return a copy with some keys changed.

        Parameters
        ----------
        changes : mapping, optional
            Dotted key -> new value (``{"ice.thickness": 0.04}``).
        **kwargs
            ``bundle="triple"`` switches the bundle (the shedding index is reset
            to that bundle's default unless given).
        """
        values = dict(self.values)
        bundle = kwargs.pop("bundle", self.bundle)
        if kwargs:
            raise SceneError(f"unknown argument(s) {sorted(kwargs)}; pass dotted keys in a mapping")
        changes = dict(changes or {})
        if bundle != self.bundle and "ice.shedding_subconductor" not in changes:
            values.pop("ice.shedding_subconductor")
        # A shedding span at the old section's default (its middle span) follows a new span count
        # to the new middle; one chosen elsewhere stays (docs/model.md §16).
        if ("section.spans" in changes and "shedding.span" not in changes
                and values["shedding.span"] == (values["section.spans"] + 1) // 2):
            values.pop("shedding.span")
        new_name = changes.get("conductor.name")
        if isinstance(new_name, str) and conductors.find(new_name) is not conductors.find(
                self["conductor.name"]):
            for key in conductors.CATALOGUE_KEYS:  # another conductor: its own catalogue row
                values.pop(key)
        if any(changes.get(key) is not None for key in BARE_STATE_KEYS):
            for key in BARE_STATE_KEYS:  # the bare state given anew replaces the old one
                values.pop(key)
        values.update(changes)
        return Scene(bundle, values)

    def to_dict(self) -> dict[str, Any]:
        """Return ``{"bundle": ..., key: value, ...}`` with every key (JSON-ready)."""
        return {"bundle": self.bundle, **self.values}

    def changed_keys(self) -> dict[str, Any]:
        """Keys whose value differs from the bundle preset with the same conductor (for compact
        labels; the bare-state keys not used, None, are left out)."""
        name = self["conductor.name"]
        base = Scene(self.bundle, {"conductor.name": name}) if conductors.find(name) else preset(self.bundle)
        changed = {k: v for k, v in self.values.items() if base.values[k] != v and v is not None}
        if name != DEFAULT_CONDUCTOR:
            changed = {"conductor.name": name, **changed}
        return changed


def preset(bundle: str, **changes: Any) -> Scene:
    """The paper's case for a bundle (docs/model.md §9), ice thickness 30 mm.

    Parameters
    ----------
    bundle : {"twin", "triple", "quad"}
    **changes
        Not accepted: use :meth:`Scene.with_` with dotted keys.
    """
    if changes:
        raise SceneError("preset() takes only the bundle; use .with_({'key': value})")
    return Scene(bundle, {})


MAX_SCENARIO_BYTES = 1_000_000
"""Largest scenario file read [bytes]: a scene is a few hundred bytes; a device or a stream that
never ends (``/dev/zero``) is cut off here instead of read until memory runs out."""


def read_toml(path: str | Path) -> dict[str, Any]:
    """The tables of a scenario file, read with a size limit (:data:`MAX_SCENARIO_BYTES`).

    Raises
    ------
    SceneError
        If the file cannot be read, is too large, is not UTF-8, not TOML, or nested too deeply.
    """
    path = Path(path)
    where = f"scenario file {str(path)!r}"
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise SceneError(f"{where}: cannot be read ({exc.strerror})") from None
    if len(raw) > MAX_SCENARIO_BYTES:
        raise SceneError(f"{where}: is larger than {MAX_SCENARIO_BYTES} bytes; a scenario is a "
                         "short TOML file")
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise SceneError(f"{where}: is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{where}: is not valid TOML ({exc})") from None
    except RecursionError:
        raise SceneError(f"{where}: is nested too deeply to be a scenario") from None
    except ValueError as exc:   # an integer literal beyond Python's 4300-digit limit
        raise SceneError(f"{where}: has a number too long to read ({str(exc).split(':')[0]})"
                         ) from None


def from_toml(path: str | Path) -> Scene:
    """Load a scenario file.

    Parameters
    ----------
    path : path-like
        TOML file with ``bundle = "..."`` and tables named after the key groups.

    Raises
    ------
    SceneError
        If the file cannot be read or parsed (see :func:`read_toml`), or any value breaks a rule.
    """
    return from_mapping(read_toml(path), source=str(path))


def from_mapping(data: Mapping[str, Any], source: str = "scenario") -> Scene:
    """Build a scene from nested tables ``{"bundle": ..., "ice": {"thickness": ...}}``."""
    bundle = data.get("bundle")
    if bundle is None:
        raise SceneError(f"{source}: 'bundle' is missing; must be one of {', '.join(BUNDLES)}")
    if not isinstance(bundle, str):
        raise SceneError(f"bundle = {bundle!r}: must be one of {', '.join(BUNDLES)}")
    values: dict[str, Any] = {}
    for group, table in data.items():
        if group == "bundle":
            continue
        if group not in GROUPS:
            close = difflib.get_close_matches(group, GROUPS, n=1)
            hint = f"; did you mean '[{close[0]}]'?" if close else f"; valid tables: {', '.join(GROUPS)}"
            raise SceneError(f"{source}: unknown table '[{group}]'{hint}")
        if not isinstance(table, dict):
            raise SceneError(f"{source}: '{group}' must be a table [{group}], got {table!r}")
        for name, value in table.items():
            key = f"{group}.{name}"
            if key not in BY_KEY:
                raise SceneError(f"{source}: " + _unknown_key_message(key))
            values[key] = value
    return Scene(bundle, values)
