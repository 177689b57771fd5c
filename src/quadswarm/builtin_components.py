"""Import the package's own stage components (each module registers its components on import)."""

from __future__ import annotations

from .control import attitude_laws, position_laws  # noqa: F401
from .coordination import components as _coordination  # noqa: F401
from .planning import components as _plan  # noqa: F401
from .vehicles import actuators, models, point_mass  # noqa: F401
