"""`legs solve`, `legs check`, `legs span`, `legs space plot` (registered by laminate.cli)."""

from __future__ import annotations


def register(sub) -> None:
    pass
