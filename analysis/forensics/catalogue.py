"""The hypotheses tried for each row of the paper's Table 1 (PD, PD+G, inverse dynamics, SMCD)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping

from scara_cosim.control import make_controller
from scara_cosim.model import nominal_parameters
from scara_cosim.sim import DEFAULT_DT

from .choices import (Setting, c21_skew, friction_label, friction_values, hypothesis, with_gains,
                      with_values)
from .hypotheses import FreeParameter, Hypothesis
from .runs import ForensicRun

__all__ = ["ROWS", "row_hypotheses", "pd_hypotheses", "pdg_hypotheses", "id_hypotheses",
           "smcd_hypotheses", "surface_notes"]


#: Smallest smooth-friction width fitted: fc/eps is the slope of the friction against
#: qd, and with M ~ 1 kg.m2 RK4 at the FMU's 0.1 ms step stays stable for eps above about
#: 4e-5 rad/s; twice that keeps a margin.
EPS_MIN = 1e-4
#: The printed sample time in the hypotheses' words (the runs sample at DEFAULT_DT).
_DT_WORDS = f"{DEFAULT_DT * 1e3:g} ms"


def _printed(controller: str) -> dict[str, float]:
    """The paper's gains of a registry controller, one value per gain (they are diagonal)."""
    return {k: v[0] for k, v in make_controller(controller).gains().items()}


def _eps(starts=(1e-3, 3e-2)) -> FreeParameter:
    # Below ~1e-4 rad/s the tanh is stiffer than the FMU's internal RK4 step can follow.
    return FreeParameter("eps", EPS_MIN, 3.0, starts)


def _common(row: str, s: Setting, controller: str, gains=()) -> list[Hypothesis]:
    """Hypotheses every row gets: sampled as printed, continuous control, sums, friction, C21."""
    base = s.base(controller, gains=gains)
    p = nominal_parameters()
    words = {"plant_friction": friction_label("sign"), "compensated_friction": "as the plant"}
    out = [
        hypothesis(row, f"{row}-as-printed", "The paper's law and values"
                   + (" (the PD gains: the paper gives none)" if row == "id" else "")
                   + f", sampled at {_DT_WORDS} with zero-order hold, sign() friction with exact "
                   "stiction, start at rest at q = (0, 0): our reproduction.", base, **words),
        hypothesis(row, f"{row}-continuous", "As printed, but the controller inside the ODE "
                   "(evaluated at every solver stage, as with MATLAB's ode45), on the "
                   "model-exchange FMU with the friction switches located by the solver.",
                   base.replace(loop="continuous"), **words),
        hypothesis(row, f"{row}-rectangle-sums", "As printed, with ISE and ITSE as left "
                   f"rectangle sums of the {_DT_WORDS} samples instead of the trapezoidal rule.",
                   base.replace(rule="rectangle"), **words),
        hypothesis(row, f"{row}-c21-skew", f"As printed, with C21 = {p.C12_s2:g} sin(q2) qd1 "
                   "(skew-symmetric Mdot - 2C) in the plant and in any model the law uses, "
                   f"instead of the printed {p.C21_s2:g}.",
                   base.replace(plant=c21_skew(), model=c21_skew() if row != "pd" else {}),
                   **words),
    ]
    compensates = row != "pd"
    for kind, what in (("viscous", "f = fc qd (the viscous friction the text calls it)"),
                       ("none", "no Coulomb friction")):
        fr = friction_values(kind)
        out.append(hypothesis(
            row, f"{row}-friction-{kind}", f"As printed, with {what} in the plant"
            + (" and in the law's model." if compensates else "."),
            base.replace(plant=fr, model=fr if compensates else {}),
            plant_friction=friction_label(kind),
            compensated_friction=friction_label(kind) if compensates else "none (no model)"))
    smooth = friction_values("smooth", s.friction_eps)
    out.append(hypothesis(
        row, f"{row}-friction-smooth", "As printed, with smooth friction fc tanh(qd/eps) in the "
        "plant" + (" and in the law's model" if compensates else "") + f", eps = "
        f"{s.friction_eps:.3g} rad/s (the reproduction's friction probe).",
        base.replace(plant=smooth, model=smooth if compensates else {}),
        plant_friction=friction_label("smooth", s.friction_eps),
        compensated_friction="as the plant" if compensates else "none (no model)"))
    if row in ("pd", "pdg"):  # a model-based law cancels smooth friction for any eps
        out.append(hypothesis(
            row, f"{row}-friction-smooth-fit", "As printed, with smooth friction fc "
            "tanh(qd/eps) in the plant" + (" and in the law's model" if compensates else "")
            + ", eps free.", base, free=(_eps(),),
            apply=with_values(plant={"friction_eps": "eps"},
                              model={"friction_eps": "eps"} if compensates else {}),
            plant_friction="fc tanh(qd / eps), eps free"))
    return out


def pd_hypotheses(s: Setting) -> list[Hypothesis]:
    """PD (eq. 21): what explains the 2-6 % left (start pose, sampling, sums, friction)."""
    row = "pd"
    base = s.base("pd")
    out = _common(row, s, "pd")

    def start(b: ForensicRun, v: Mapping[str, float]) -> ForensicRun:
        return b.replace(q0=(v["q01"], v["q02"]))

    out += [
        hypothesis(row, "pd-sample-time", "As printed, with a longer sample time (and index "
                   f"sums) dt, free from {_DT_WORDS} up; shorter ones tend to the continuous loop.",
                   base, free=(FreeParameter("dt", DEFAULT_DT, 2e-2, (DEFAULT_DT, 5e-3)),),
                   apply=with_values(fields={"dt": "dt"})),
        hypothesis(row, "pd-start-pose", "As printed, from a free start pose at rest.", base,
                   free=(FreeParameter("q01", -0.6, 0.6, (0.0, 0.1), log=False),
                         FreeParameter("q02", -0.6, 0.6, (0.0, 0.3), log=False)),
                   apply=start),
    ]
    return out


def pdg_hypotheses(s: Setting) -> list[Hypothesis]:
    """PD+G (eq. 20): the friction in the plant and, separately, in the compensation."""
    row = "pdg"
    base = s.base("pdg")
    out = _common(row, s, "pdg")
    out += [
        hypothesis(row, "pdg-smooth-plant-sign-compensation", "Smooth friction fc tanh(qd/eps) "
                   "in the plant (eps free), the compensation with sign() as printed.", base,
                   free=(_eps(),), apply=with_values(plant={"friction_eps": "eps"}),
                   plant_friction="fc tanh(qd / eps), eps free",
                   compensated_friction=friction_label("sign")),
        hypothesis(row, "pdg-sign-plant-smooth-compensation", "sign() friction with stiction in "
                   "the plant, the compensation smooth fc tanh(qd/eps) (eps free).", base,
                   free=(_eps(),), apply=with_values(model={"friction_eps": "eps"}),
                   plant_friction=friction_label("sign"),
                   compensated_friction="fc tanh(qd / eps), eps free"),
        hypothesis(row, "pdg-no-compensation", "The PD+G gains without the friction term "
                   "(a PD): whether the compensation matters at all.",
                   base.replace(model=friction_values("none")),
                   plant_friction=friction_label("sign"), compensated_friction="none"),
    ]
    return out


def _id_gain_fits(s: Setting, row: str) -> list[Hypothesis]:
    kp = FreeParameter("kp", 0.05, 1e4, (40.0, 2.0, 400.0))
    kv = FreeParameter("kv", 0.05, 1e3, (10.0, 1.0, 40.0))
    shared = with_gains({"kp": "kp", "kv": "kv"})
    p = nominal_parameters()
    no_viscous = {"C11_0": 0.0, "C22_0": 0.0}
    no_coriolis = {"C11_s2": 0.0, "C12_s2": 0.0, "C21_s2": 0.0}
    smooth = friction_values("smooth", s.friction_eps)
    variants = (
        ("exact", "the exact model", {}, {}),
        ("no-friction", "a model without the friction term f(qd)", friction_values("none"), {}),
        ("no-viscous", f"a model without the viscous diagonal of C ({p.C11_0:g}, {p.C22_0:g})",
         no_viscous, {}),
        ("no-coriolis", "a model without the Coriolis and centrifugal terms of C",
         no_coriolis, {}),
        ("no-c", "a model without C(q, qd) at all", no_viscous | no_coriolis, {}),
        # the plant that explains PD+G: smooth friction, which the model cancels
        ("smooth-no-viscous", f"smooth friction (eps = {s.friction_eps:g} rad/s) in plant "
         "and model, the model without the viscous diagonal of C", smooth | no_viscous, smooth),
        ("smooth-no-c", f"smooth friction (eps = {s.friction_eps:g} rad/s) in plant and "
         "model, the model without C(q, qd) at all", smooth | no_viscous | no_coriolis, smooth),
    )
    out = []
    for key, words, model, plant in variants:
        out.append(hypothesis(
            row, f"id-gains-{key}", f"Inverse dynamics with {words}; Kp and Kv free, "
            "the same on both joints.", s.base("id", model=model, plant=plant), free=(kp, kv),
            apply=shared, controller_model_words=words))
    per_joint = tuple(FreeParameter(f"{g}{j}", p.lower, p.upper, p.starts)
                      for g, p in (("kp", kp), ("kv", kv)) for j in (1, 2))
    out.append(hypothesis(
        row, "id-gains-per-joint", "Inverse dynamics with the exact model; Kp and Kv free "
        "per joint (four free values for four numbers: a fit, not an explanation).",
        s.base("id"), free=per_joint,
        apply=with_gains({"kp": ("kp1", "kp2"), "kv": ("kv1", "kv2")})))
    out.append(hypothesis(
        row, "id-gains-critical-no-friction", "Inverse dynamics with a model without f(qd); "
        "Kp free, Kv = 2 sqrt(Kp) (critically damped error dynamics).",
        s.base("id", model=friction_values("none")), free=(kp,),
        apply=lambda b, v: b.replace(gains={"kp": v["kp"], "kv": 2.0 * math.sqrt(v["kp"])})))
    return out


def id_hypotheses(s: Setting) -> list[Hypothesis]:
    """Inverse dynamics (eq. 19): the unknown gains, with the law's model exact or not."""
    row = "id"
    out = _common(row, s, "id")
    pdg = make_controller("pdg").gains()
    words = ", ".join(f"{k} = diag({v[0]:g}, {v[1]:g})" for k, v in pdg.items())
    out.append(hypothesis(
        row, "id-pdg-gains", f"Inverse dynamics with the PD+G gains ({words}) instead of "
        "the PD gains.", s.base("id", gains=pdg), gains_words=f"the PD+G gains: {words}"))
    return out + _id_gain_fits(s, row)


def surface_notes(values: Mapping[str, float]) -> dict:
    """Whether an SMCD surface (lp, li, ld, printed when not free) meets lp^2 > 4 ld li."""
    g = _printed("smcd")
    lp, li, ld = (values.get(k, g[k]) for k in ("lp", "li", "ld"))
    disc = lp * lp - 4.0 * ld * li
    return {"lp": lp, "li": li, "ld": ld, "lp2": lp * lp, "four_ld_li": 4.0 * ld * li,
            "condition_met": bool(disc > 0.0),
            "damping_ratio": lp / (2.0 * math.sqrt(ld * li)) if ld * li > 0 else None}


def _smcd_free(names, controller="smcd") -> tuple[FreeParameter, ...]:
    g = _printed(controller)
    bounds = {"lp": (1e-3, 1e3), "li": (1e-3, 1e4), "ld": (1e-3, 1e2),
              "delta": (1e-3, 1e3), "beta": (1e-3, 1e2)}
    other = {"lp": (14.2, 5.0), "li": (70.0, 5.0), "ld": (0.5, 0.5), "delta": (1.2, 5.0),
             "beta": (0.6, 0.1)}
    return tuple(FreeParameter(n, *bounds[n], (g[n], *other[n])) for n in names)


def smcd_hypotheses(s: Setting) -> list[Hypothesis]:
    """SMCD (eq. 10-16): the surface gains free, printed values permuted, task space."""
    row = "smcd"
    out = _common(row, s, "smcd")
    g = _printed("smcd")
    names = ("lp", "li", "ld")
    for perm in itertools.permutations(names):
        if perm == names:
            continue
        gains = {n: g[p] for n, p in zip(names, perm)}
        label = ", ".join(f"{n} = {v:g}" for n, v in gains.items())
        out.append(hypothesis(
            row, "smcd-swapped-" + "-".join(perm), f"The printed values of lp, li, ld in "
            f"another order ({label}): a misprint of which value is which.",
            s.base("smcd", gains=gains), notes=lambda v, gg=gains: surface_notes(gg)))
    for free, words in ((("lp",), "lp free, li and ld printed"),
                        (("lp", "li"), "lp and li free, ld printed"),
                        (("lp", "li", "ld"), "lp, li and ld free, delta and beta printed"),
                        # Scaling all five values by one factor leaves the law unchanged
                        # (s scales, s / (|s| + beta) does not): four carry everything.
                        (("lp", "li", "ld", "delta"), "lp, li, ld and delta free, beta "
                         "printed (the law does not change when all five values are scaled "
                         "together, so this is every SMCD)")):
        out.append(hypothesis(
            row, "smcd-free-" + "-".join(free), f"Joint-space SMCD with {words}.",
            s.base("smcd"), free=_smcd_free(free), apply=with_gains({n: n for n in free}),
            notes=surface_notes, local_fits=2))
    smooth = friction_values("smooth", s.friction_eps)
    out.append(hypothesis(
        row, "smcd-smooth-free-lp-li-ld", "Joint-space SMCD with lp, li and ld free, on the "
        f"plant that explains PD+G: smooth friction (eps = {s.friction_eps:g} rad/s) in plant "
        "and model.", s.base("smcd", plant=smooth, model=smooth), free=_smcd_free(names),
        apply=with_gains({n: n for n in names}), notes=surface_notes, local_fits=2))
    out.append(hypothesis(
        row, "smcd-task-free-lp-li-ld", "Task-space SMCD (the paper's stated intent: the "
        "law on the end-effector error) with lp, li and ld free.", s.base("smcd-task"),
        free=_smcd_free(names, "smcd-task"), apply=with_gains({n: n for n in names}),
        notes=surface_notes, local_fits=2))
    return out


#: Hypothesis builders per row, in the paper's order.
ROWS: Mapping[str, Callable[[Setting], list[Hypothesis]]] = {
    "pd": pd_hypotheses, "pdg": pdg_hypotheses, "id": id_hypotheses, "smcd": smcd_hypotheses,
}


def row_hypotheses(row: str, setting: Setting) -> list[Hypothesis]:
    """Every hypothesis of ``row``.

    Raises
    ------
    ValueError
        For a row that is not one of :data:`ROWS`.
    """
    if row not in ROWS:
        raise ValueError(f"row {row!r} is not one of {sorted(ROWS)}")
    return ROWS[row](setting)
