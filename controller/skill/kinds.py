"""The skill kinds a model file may name (``skill.kind``), and rebuilding a skill from its dictionary."""

from __future__ import annotations

from typing import Any

from wary.controller.skill.base import SkillModel
from wary.controller.skill.dmp import DMP
from wary.controller.skill.dsgmr import DSGMR


def skill_from_dict(d: dict[str, Any]) -> SkillModel:
    """Rebuild a skill model from ``to_dict`` output, dispatching on ``d["kind"]`` (dmp, dsgmr)."""
    kinds: dict[str, type] = {DMP.kind: DMP, DSGMR.kind: DSGMR}
    kind = d.get("kind") if isinstance(d, dict) else None
    if kind not in kinds:
        raise ValueError(f"kind: expected one of {sorted(kinds)}, got {kind!r}")
    return kinds[kind].from_dict(d)
