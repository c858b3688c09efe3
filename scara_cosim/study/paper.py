"""The paper's published numbers (Table 1 and section 4.2), kept apart from anything we compute."""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["PAPER_CONTROLLERS", "PAPER_LABELS", "PAPER_TABLE1", "PAPER_FP_TOLERATED",
           "PAPER_WITHOUT_GAINS", "paper_row"]

#: Controllers the paper reports on, in its column order.
PAPER_CONTROLLERS = ("pd", "pdg", "id", "smcd")

#: The names the paper gives them, used in our tables and figures.
PAPER_LABELS = MappingProxyType({"pd": "PD", "pdg": "PD+G", "id": "Inverse dynamics",
                                 "smcd": "SMCD"})

#: The paper's controllers whose gains it does not print: our defaults stand in
#: (docs/model.md, "Where the paper is wrong or silent", row 8).
PAPER_WITHOUT_GAINS = frozenset({"id"})

#: The paper's Table 1: ISE and ITSE of the x and y tracking errors over experiment 1
#: (130 s, no perturbation). Source: Eng. Proc. 2024, 77, 18, Table 1 (docs/experiments.md).
PAPER_TABLE1 = MappingProxyType({
    "pd": MappingProxyType({"ise": (0.05944, 0.1115), "itse": (1.913, 2.99)}),
    "pdg": MappingProxyType({"ise": (0.0584, 0.1068), "itse": (0.6313, 0.8451)}),
    "id": MappingProxyType({"ise": (0.0334, 0.0624), "itse": (0.5995, 0.9947)}),
    "smcd": MappingProxyType({"ise": (0.00503, 0.0125), "itse": (0.00150, 0.00083)}),
})

#: The paper's largest tolerated inertia perturbation factor FP per controller
#: (section 4.2), perturbation from t = 130 s of a 260 s run.
PAPER_FP_TOLERATED = MappingProxyType({"pd": 110.0, "pdg": 90.0, "id": 82.0, "smcd": 163.0})


def paper_row(controller: str) -> dict | None:
    """Table 1 row of ``controller`` as ``{"ise": {"x", "y"}, "itse": {"x", "y"}}``.

    Variants the paper does not have (e.g. "smcd-task") give None.
    """
    row = PAPER_TABLE1.get(controller)
    if row is None:
        return None
    return {k: {"x": v[0], "y": v[1]} for k, v in row.items()}
