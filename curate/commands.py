"""`legs eval` and `legs curate`: thin command-line layers over curate's library.

Heavy imports (mujoco, torch, matplotlib, ray) happen inside the handlers so
that `legs --help` stays fast.
"""

from __future__ import annotations


def register(sub) -> None:
    _register_eval(sub)
    _register_curate(sub)


# --- legs eval (evaluation of every design: curate/evaluate.py) -------------------------------

def _register_eval(sub) -> None:
    p = sub.add_parser("eval", help="evaluate a policy on every design: feasible command cells, score, COT")
    p.set_defaults(func=_run_eval)


def _run_eval(args) -> int:
    from laminate.errors import InputError

    raise InputError("legs eval: not built yet")


# --- legs curate (metrics, selection, trends, figures, report: curate/curation.py) -------------

def _register_curate(sub) -> None:
    p = sub.add_parser("curate", help="metrics, standout designs, trends, figures and report from eval_cells.csv")
    p.set_defaults(func=_run_curate)


def _run_curate(args) -> int:
    from laminate.errors import InputError

    raise InputError("legs curate: not built yet")
