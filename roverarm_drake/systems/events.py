"""A small helper for events that fire once at a given time."""

from __future__ import annotations

from collections.abc import Callable

from pydrake.systems.framework import Context, DiscreteValues, EventStatus, LeafSystem

#: Period (s) of a periodic event meant to fire once: far beyond any simulation.
ONCE_PERIOD = 1e9


def declare_discrete_update_at(
    system: LeafSystem, time: float, update: Callable[[Context, DiscreteValues], EventStatus]
) -> None:
    """Declare a discrete update of ``system`` at ``time`` (s), once.

    pydrake offers no one-shot timed event, so this is a periodic event whose
    period (1e9 s) no simulation reaches twice. The integrator step that ends
    at ``time`` sees the state before the update, the next step the state after.
    """
    system.DeclarePeriodicDiscreteUpdateEvent(period_sec=ONCE_PERIOD, offset_sec=time, update=update)
