"""Human approach speeds of ISO 13855:2010 (positioning of safeguards with respect to the
approach speeds of parts of the human body), the speed limits of scripted and learned humans.

ISO 13855:2010 positions a safeguard at S = K T + C, with K the approach speed of the body
part: K = 2000 mm/s for a hand or arm reaching toward the hazard (its clause 6), and
K = 1600 mm/s for a person walking toward it (its clause 6.3, approach parallel to the
detection zone). The package bounds a person's hand speed and walking speed by these, so that
a learned human cannot win by moving faster than a person can (``docs/sources/iso_13855.md``).
"""

from __future__ import annotations

__all__ = ["HAND_SPEED_MAX_M_S", "WALK_SPEED_MAX_M_S"]

HAND_SPEED_MAX_M_S = 2.0
"""ISO 13855:2010 approach speed of a hand or arm (m/s): K = 2000 mm/s."""

WALK_SPEED_MAX_M_S = 1.6
"""ISO 13855:2010 walking approach speed (m/s): K = 1600 mm/s."""
