"""Builds the tests' PD controller FMU as other tools export it: other names, another sign, degrees, and the maps that make each the pd law.

Each :data:`FOREIGN` FMU is the C PD of tests/support/controller_fmu/ compiled with its
own defines (``PD_NEGATED``: it outputs the torques' negatives; ``PD_DEGREES``: its
gains start per degree) and described under other names:

- ``simulink``: inputs ``In1`` ... ``In8`` and outputs ``Out1``, ``Out2`` of the other
  sign, in radians; :data:`MAPS` renames them and flips the sign, so the mapped run is
  the pd law to the last bit.
- ``modelica``: inputs ``theta1``, ``omega1``, ``theta1_ref`` ... in degrees and degrees
  per second, gains per degree, outputs ``tau1``, ``tau2`` in N.m; mapped with the factor
  57.29577951308232 (180/pi), it is the pd law up to rounding.
"""

from __future__ import annotations

import dataclasses
import re
import tempfile
import zipfile
from pathlib import Path

from . import controller_fmus as cf

__all__ = ["Foreign", "FOREIGN", "DEGREE", "MAPS", "build_foreign_fmu", "ForeignFmus",
           "degree_law"]

#: Degrees per radian, as the maps write it (repr of 180 / pi).
DEGREE = 57.29577951308232


@dataclasses.dataclass(frozen=True)
class Foreign:
    """One foreign convention: the C defines and the FMU's names of the PD's variables."""

    name: str
    defines: tuple[str, ...]
    names: tuple[tuple[str, str], ...]   # (the PD's name, this FMU's)
    gain_scale: float                    # its gains' start values are the PD's times this


_PD_INPUTS = cf.INPUTS  # q1, q2, qd1, qd2, q1d, q2d, q1d_dot, q2d_dot

FOREIGN = {f.name: f for f in (
    Foreign("simulink", ("PD_NEGATED",),
            tuple((n, f"In{i}") for i, n in enumerate(_PD_INPUTS, start=1))
            + (("tau1", "Out1"), ("tau2", "Out2")), 1.0),
    Foreign("modelica", ("PD_DEGREES",),
            (("q1", "theta1"), ("q2", "theta2"), ("qd1", "omega1"), ("qd2", "omega2"),
             ("q1d", "theta1_ref"), ("q2d", "theta2_ref"), ("q1d_dot", "omega1_ref"),
             ("q2d_dot", "omega2_ref")), 1.0 / DEGREE),
)}

#: The ``--map`` of each foreign FMU that makes it the pd law.
MAPS = {
    "simulink": ",".join([f"In{i}={n}" for i, n in enumerate(_PD_INPUTS, start=1)]
                         + ["tau1=-1*Out1", "tau2=-1*Out2"]),
    "modelica": ",".join(f"{own}={DEGREE!r}*{pd}" for pd, own in FOREIGN["modelica"].names),
}


def _renamed(text: str, foreign: Foreign) -> str:
    for pd_name, own in foreign.names:
        text, n = re.subn(f'name="{pd_name}"', f'name="{own}"', text)
        if n != 1:
            raise ValueError(f"{pd_name!r} is declared {n} times in the description")
    for gain in ("kp1", "kp2", "kv1", "kv2"):
        start = cf.START[gain]
        scaled = start / DEGREE if foreign.gain_scale != 1.0 else start
        text, n = re.subn(rf'(name="{gain}".*?start="){re.escape(repr(start))}"',
                          lambda m, v=scaled: f'{m.group(1)}{v!r}"', text, count=1,
                          flags=re.DOTALL)
        if n != 1:
            raise ValueError(f"no start value of {gain} in the description")
    return text


def _variant(foreign: Foreign, base: str) -> cf.Variant:
    spec = cf.VARIANTS[base]
    return dataclasses.replace(spec, name=f"{foreign.name}_{base}",
                               defines=spec.defines + foreign.defines,
                               description=f"{spec.description}, {foreign.name} names")


def build_foreign_fmu(folder, foreign: str = "simulink", base: str = "feedthrough",
                      fmi_version: int = 2) -> Path:
    """Compile and zip the PD FMU of the ``base`` variant (:data:`cf.VARIANTS`) under the
    ``foreign`` convention; returns ``folder/<modelIdentifier>.fmu``."""
    spec = _variant(FOREIGN[foreign], base)
    write = cf._fmi2_description if fmi_version == 2 else cf._fmi3_description
    text = _renamed(write(spec), FOREIGN[foreign])
    identifier = cf.model_identifier(spec.name, fmi_version)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fmu = folder / f"{identifier}.fmu"
    with tempfile.TemporaryDirectory(prefix="foreign_fmu_") as scratch:
        binary = Path(scratch) / f"{identifier}.so"
        cf._compile(spec, fmi_version, binary)
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", text)
            zf.write(binary, f"binaries/{cf._PLATFORM[fmi_version]}/{identifier}.so")
    return fmu


class ForeignFmus:
    """The foreign FMUs of a session, each built into ``folder`` on its first request."""

    def __init__(self, folder) -> None:
        self.folder = Path(folder)
        self._built: dict[tuple[str, str, int], Path] = {}

    def __call__(self, foreign: str = "simulink", base: str = "feedthrough",
                 fmi_version: int = 2) -> Path:
        key = (foreign, base, fmi_version)
        if key not in self._built:
            self._built[key] = build_foreign_fmu(self.folder, *key)
        return self._built[key]


def degree_law(q, qd, q_ref, qd_ref) -> tuple[float, float]:
    """The modelica FMU's torques for inputs in radians, in its operations: the inputs
    scaled to degrees, the gains per degree (a Python twin of the mapped FMU)."""
    out = []
    for i, (kp, kv) in enumerate((("kp1", "kv1"), ("kp2", "kv2"))):
        kp_deg, kv_deg = cf.START[kp] / DEGREE, cf.START[kv] / DEGREE
        out.append(kv_deg * (qd_ref[i] * DEGREE - qd[i] * DEGREE)
                   + kp_deg * (q_ref[i] * DEGREE - q[i] * DEGREE))
    return out[0], out[1]
