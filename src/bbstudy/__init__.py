"""bbstudy: arm stiffness and stability in the ball-bouncing task, rebuilt from one command."""

__version__ = "0.2.0"
