"""The nearest model: which parameters, within plausible ranges, would reproduce each of
the paper's cheap claims, and how far they are from what the paper states.

Submodules: :mod:`.space` (the search space of config section ``nearest`` and the
distance), :mod:`.cheap` (the cheap tables of one config, vectorised), :mod:`.search`
(the Optuna searches on a journal, seeded and resumable; the margins come from the
claims layer, :mod:`bbstudy.claims.margins`, through :mod:`bbstudy.claims.nearest`),
:mod:`.readings` (a nearest set as a reading's overrides).

Design notes: ``docs/design.md``, section ``bbstudy.studies.nearest``.
"""
