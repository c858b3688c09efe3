"""The study's controllers: a law with its gains under a key, the paper's four and our named variants."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping
from pathlib import Path

from scara_cosim.control import (CONTROLLERS, controller_label, design_surface, is_fmu_path,
                                 is_import_path, make_controller)
from scara_cosim.fmi import ControllerDescription
from scara_cosim.fmi.map_forms import as_variable_map
from scara_cosim.fmi.variable_map import VariableMap, VariableMapError
from scara_cosim.sim.fmu_controller import checked_controller_fmu, controller_for_run

from .paper import PAPER_CONTROLLERS, PAPER_LABELS

__all__ = ["ControllerSpec", "as_spec", "NOT_THE_PAPERS", "DESIGNED_ZETA", "designed_smcd_gains",
           "study_specs", "study_labels", "short_label", "apply_gain_changes"]


@dataclasses.dataclass(frozen=True)
class ControllerSpec:
    """A controller of a study: a law with its gains, under its own result key.

    Attributes
    ----------
    key : str
        Name of the results (``"smcd-designed"``); the registry name for the paper's laws.
    controller : str
        Registry name of the law (``"smcd"``), an import path ``package.module:ClassName``
        of a law of your own (resolved by :func:`scara_cosim.control.registry.resolve_controller`),
        or the path of a controller FMU (``.fmu``, docs/controller-fmus.md).
    gains : tuple of (name, value) pairs
        Constructor arguments (a controller FMU's parameters); empty for the paper's
        values (or the class's or the FMU's defaults).
    label : str
        Human-readable name for tables and figures; when empty, the class's ``label`` or
        its class name (a controller FMU's model name).
    paper : bool
        True when this is one of the paper's controllers with the paper's values (it then
        has a row of the paper's to compare with).
    variable_map : VariableMap or None
        A controller FMU's variable map (docs/controller-fmus.md#names-and-units): its
        names and units in the interface's terms. Given as a VariableMap, its text
        (``"theta1=57.29577951308232*q1,..."``), a mapping of entries or an .ssd or .ssp
        file, it is kept parsed, so that it travels with the spec to the workers.
    description : ControllerDescription or None
        A controller FMU's model description, read where the spec is made (not compared);
        None for a law.
    """

    key: str
    controller: str
    gains: tuple = ()
    label: str = ""
    paper: bool = False
    variable_map: VariableMap | None = None
    #: A controller FMU's model description: read once, where the spec is first made, then
    #: carried by ``dataclasses.replace`` and :meth:`with_gains`, so that a changed spec
    #: checks its gains against it without opening the FMU again. None for a law.
    description: ControllerDescription | None = dataclasses.field(default=None, repr=False,
                                                                  compare=False)

    def __post_init__(self) -> None:
        # A name that does not resolve, or bad gains, fail here, early, in the parent.
        if is_fmu_path(self.controller):
            self._set_map()
            known = self.description
            if known is not None and known.variable_map != self.variable_map:
                known = None  # described under another map: read it again
            found = checked_controller_fmu(self.controller, dict(self.gains), known,
                                           self.variable_map)
            object.__setattr__(self, "description", found)
        elif self.variable_map:
            raise ValueError(f"controller {self.key!r}: a variable map is for a controller "
                             f"FMU; {self.controller!r} is a law")
        else:
            self.build()  # a law is built to check it; no FMU is opened
        if not self.label:
            label = (f"{self.description.model_name}, controller FMU "
                     f"{Path(self.controller).name}{NOT_THE_PAPERS}"
                     if is_fmu_path(self.controller) else controller_label(self.controller))
            object.__setattr__(self, "label", label)

    def _set_map(self) -> None:
        try:
            found = as_variable_map(self.variable_map, f"the map of {self.key}")
        except VariableMapError as exc:
            raise ValueError(f"controller {self.key!r}: {exc}") from None
        object.__setattr__(self, "variable_map", found)

    def build(self, located: str | None = None):
        """A fresh controller object; ``located`` is where this process has the
        controller FMU the spec names (a worker's copy), if it names one."""
        return controller_for_run(self.controller, dict(self.gains), located, self.variable_map)

    def with_gains(self, **changes) -> ControllerSpec:
        """This spec with some gains replaced (no longer the paper's when any is given)."""
        gains = dict(self.gains)
        gains.update(changes)
        return dataclasses.replace(self, gains=tuple(gains.items()),
                                   paper=self.paper and not changes)


def as_spec(item: str | ControllerSpec, variable_map: object = None) -> ControllerSpec:
    """A spec for a registry name (the paper's gains), an import path, or the spec itself.

    An import path ``package.module:ClassName`` is its own key, labelled by its class
    (:func:`scara_cosim.control.registry.controller_label`), and is not the paper's; so
    is the path of a controller FMU, labelled by its model name, with its
    ``variable_map`` if it needs one.
    """
    if isinstance(item, ControllerSpec):
        return item if variable_map is None else dataclasses.replace(item,
                                                                     variable_map=variable_map)
    if is_import_path(item) or is_fmu_path(item):
        return ControllerSpec(key=item, controller=item, variable_map=variable_map)
    return ControllerSpec(key=item, controller=item, label=item,
                          paper=item in PAPER_CONTROLLERS)


#: What a study label of a law or variant the paper does not have ends with.
NOT_THE_PAPERS = " (not the paper's)"

#: Damping ratio of the variant SMCD surface: > 1, so lp^2 > 4 ld li holds (paper eq. 18).
DESIGNED_ZETA = 1.2


def designed_smcd_gains(zeta: float = DESIGNED_ZETA) -> dict[str, float]:
    """(lp, li) of an SMCD surface with the paper's ld and natural frequency and damping zeta.

    Uses :func:`scara_cosim.control.surface_design.design_surface`; zeta > 1 meets the
    paper's own condition lp^2 > 4 ld li for distinct real roots.
    """
    g = make_controller("smcd").gains()
    ld, li = g["ld"][0], g["li"][0]
    lp_d, li_d = design_surface(ld, zeta, math.sqrt(li / ld))
    return {"lp": float(lp_d), "li": float(li_d)}


def study_specs(keys: Iterable[str] | None = None,
                gain_changes: Mapping[str, Mapping[str, object]] | None = None,
                variable_maps: Mapping[str, object] | None = None
                ) -> tuple[ControllerSpec, ...]:
    """The controllers of the reproduction, in report order.

    Every registered law (:data:`~scara_cosim.control.registry.CONTROLLERS`), in its
    order: the paper's four with the paper's values and names, the others (``smcd-task``,
    the SMCD on the Cartesian error) labelled as not the paper's; then ``smcd-designed``,
    the SMCD with a surface that meets lp^2 > 4 ld li (:func:`designed_smcd_gains`). A key may also
    be an import path ``package.module:ClassName``: a law of your own with its class's
    defaults, labelled by its class, with no paper value (see
    :func:`~scara_cosim.study.experiments.as_spec`).

    Parameters
    ----------
    keys : iterable of str, optional
        Keep only these, in this order.
    gain_changes : mapping, optional
        Key to gain changes (``{"pd": {"kp": 60}}``); a changed paper controller is no
        longer labelled as the paper's.
    variable_maps : mapping, optional
        Controller FMU key to its variable map (:attr:`ControllerSpec.variable_map`).

    Raises
    ------
    ValueError
        For an unknown key, an import path that does not resolve, a bad gain, or a map
        for a key that is not a controller FMU of the study (the message names it; a :class:`~scara_cosim.control.registry.ControllerError` for the
        last two).

    See Also
    --------
    ControllerSpec : one controller of the study, its gains and label.

    Examples
    --------
    >>> from scara_cosim.study import study_specs
    >>> [spec.key for spec in study_specs(["pd", "smcd"])]
    ['pd', 'smcd']
    >>> study_specs(["pd"])[0].label
    'PD'
    """
    specs = [ControllerSpec(k, k, (), PAPER_LABELS[k], paper=True) if k in PAPER_CONTROLLERS
             else ControllerSpec(k, k, (), f"{controller_label(k)}{NOT_THE_PAPERS}")
             for k in CONTROLLERS]
    specs.append(ControllerSpec(
        "smcd-designed", "smcd", tuple(designed_smcd_gains().items()),
        f"SMCD, surface with zeta = {DESIGNED_ZETA:g}{NOT_THE_PAPERS}"))
    by_key = {s.key: s for s in specs}
    chosen = list(by_key) if keys is None else list(keys)
    unknown = [k for k in chosen
               if k not in by_key and not (is_import_path(k) or is_fmu_path(k))]
    if unknown:
        raise ValueError(f"unknown controller key(s) {unknown}; choose from {list(by_key)}, "
                         "or give an import path 'package.module:ClassName' or a controller "
                         "FMU 'path/to/controller.fmu'")
    maps = dict(variable_maps or {})
    stray = [k for k in maps if k not in chosen or not is_fmu_path(k)]
    if stray:
        raise ValueError(f"a variable map for {stray}, which is not a controller FMU of the "
                         f"study; its controller FMUs are {[k for k in chosen if is_fmu_path(k)]}")
    return tuple(apply_gain_changes([by_key[k] if k in by_key else as_spec(k, maps.get(k))
                                     for k in chosen], gain_changes or {}))


def study_labels() -> dict[str, str]:
    """Key to label of every controller of the study, as tables and figures name them."""
    return {spec.key: spec.label for spec in study_specs()}


def short_label(label: str) -> str:
    """A label without its parenthesised remark, for axes and prose.

    ``"SMCD, task space (not the paper's)"`` becomes ``"SMCD, task space"``; a label
    without one is returned as it is.
    """
    return label.split(" (")[0]


def apply_gain_changes(specs: Iterable[ControllerSpec],
                       changes: Mapping[str, Mapping[str, object]]) -> list[ControllerSpec]:
    """Specs with the gain changes of their key applied (and relabelled when changed)."""
    out = []
    keys = set()
    for spec in specs:
        keys.add(spec.key)
        change = dict(changes.get(spec.key, {}))
        if change:
            text = ", ".join(f"{k}={v}" for k, v in change.items())
            # Drop only our own suffix: a label of your own may hold parentheses.
            base = spec.label.removesuffix(NOT_THE_PAPERS)
            spec = dataclasses.replace(spec.with_gains(**change), label=f"{base} with {text}")
        out.append(spec)
    missing = set(changes) - keys
    if missing:
        raise ValueError(f"gain changes for {sorted(missing)}, which is not in the study")
    return out
