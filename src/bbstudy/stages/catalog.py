"""The names the command line offers and checks, from the layers below the stages: the
models, engines and contact ends a run can choose (:mod:`bbstudy.model.registry`). Light:
the command line imports it at start-up."""

from __future__ import annotations

from bbstudy.model.registry import ALL_ENGINES, CONTACT_ENDS, ENGINES, MODELS

__all__ = ["ALL_ENGINES", "CONTACT_ENDS", "ENGINES", "MODELS"]
