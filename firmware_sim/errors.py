"""The project's own error types, so callers can tell bad input from bugs."""


class UvsitlError(Exception):
    """Base of every error uvsitl reports to a user as a one-line message."""


class PlanError(UvsitlError, ValueError):
    """A dive that cannot be planned: infeasible thrust, non-finite input, or a goal beyond the limits."""
