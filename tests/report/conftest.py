"""Figures are closed after every test (pyplot keeps them; more than 20 open is a warning)."""

import matplotlib.pyplot as plt
import pytest

import bbstudy.report.figures  # noqa: F401  (selects the Agg backend, as the stages do)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")
