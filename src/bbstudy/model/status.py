"""Status codes of a bounce, shared by the map, the simulators and the sweeps.

A failed row keeps its first failure code; it is never dropped from a table.
"""

OK = 0
PHASE = 1  #: |x_r| > A at the end of contact: eq. (7) undefined
FLIGHT = 2  #: no positive flight-time root, eq. (8)
NOT_RISING = 3  #: the ball leaves the racket moving down (no apex, no flight)
DIVERGED = 4  #: a state became non-finite or left the physical range
NO_SEPARATION = 5  #: continuous simulator: the ball never separated
SOLVER = 6  #: continuous simulator: the ODE solver failed

NAMES = {
    OK: "ok",
    PHASE: "phase",
    FLIGHT: "flight",
    NOT_RISING: "not_rising",
    DIVERGED: "diverged",
    NO_SEPARATION: "no_separation",
    SOLVER: "solver",
}


def name(code):
    """Reason string of a status code."""
    return NAMES[int(code)]
