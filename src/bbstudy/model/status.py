"""Status codes of a bounce, shared by the map, the simulators and the sweeps.

A failed row keeps its first failure code; it is never dropped from a table. Numerical
extremes that pass the config's validation fail rows with these codes too,
never with an exception: parameters whose contact dynamics overflow
(:func:`bbstudy.model.contact.contact_defined`) are ``diverged`` from the first row in
every engine; an integration segment that needs more than
:data:`bbstudy.model.integration.MAX_STEPS` steps (a very stiff system) is ``solver``.
"""

OK = 0
PHASE = 1  #: |x_r| > A at the end of contact: eq. (7) undefined
FLIGHT = 2  #: no positive flight-time root, eq. (8)
NOT_RISING = 3  #: the ball leaves the racket moving down (no apex, no flight)
#: a state became non-finite or left the physical range, or the parameters' contact
#: dynamics are not finite (k_b, c_b or the contact matrix overflow)
DIVERGED = 4
NO_SEPARATION = 5  #: continuous simulator: the ball never separated
#: continuous simulator: the ODE solver failed (no step size works, a non-finite step or
#: state, or more than bbstudy.model.integration.MAX_STEPS steps in one segment)
SOLVER = 6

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
