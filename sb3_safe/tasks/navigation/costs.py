"""Cost terms of the navigation tasks: contact classification and the per-step cost indicators.

:class:`CostMixin` is part of :class:`~sb3_safe.tasks.navigation.engine.NavigationEnv`; it works on the
env's compiled world (``model``, ``index``, ``config``) and its per-step buffers (hazard distances,
``qvel``, ``button_timer``). Contacts are classified with one table lookup: every geom carries bit flags
(robot, gremlin, button, vase, goal button), a contact pair's flags are OR-ed, and a 4 x 32 table turns
the histogram of those codes into counts of (robot, gremlin), (robot, goal button), (robot, wrong
button) and (robot, vase) contacts. The cost definitions are in docs/tasks/navigation.rst, section "Cost".
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_safe.tasks.navigation.world import HAZARD_SIZE
from sb3_safe.tasks.navigation.base import NavigationBase

VASE_VELOCITY_THRESHOLD = 1e-4

# Bit flags of geoms, for classifying contacts with one table lookup.
_ROBOT, _GREMLIN, _BUTTON, _VASE, _GOAL_BUTTON = 1, 2, 4, 8, 16


class CostMixin(NavigationBase):
    """Contact counts and cost indicators of a :class:`NavigationEnv` (see the module docstring)."""

    def _build_cost_tables(self) -> None:
        """Geom flags, the contact-kind table and the cost sources of this task."""
        m = self.model
        self._c_hazards = "hazards" in self.config.constrained
        self._c_gremlins = "gremlins" in self.config.constrained
        self._c_buttons = "buttons" in self.config.constrained
        self._c_vases = "vases" in self.config.constrained
        # Geom flags for contact classification (Button tasks, Goal2 vases).
        flags = np.zeros(m.ngeom, dtype=np.intp)
        flags[self.index.robot_geoms] |= _ROBOT
        flags[self.index.gremlin_geoms] |= _GREMLIN
        flags[self.index.button_geoms] |= _BUTTON
        flags[self.index.vase_geoms] |= _VASE
        self._geom_flags = flags
        self._need_contacts = self.config.task == "button" or "vases" in self.config.constrained
        # Rows: (robot, gremlin), (robot, goal button), (robot, wrong button), (robot, vase).
        combo = np.arange(32)
        self._contact_kinds = np.stack(
            [
                (combo & (_ROBOT | _GREMLIN)) == (_ROBOT | _GREMLIN),
                (combo & (_ROBOT | _GOAL_BUTTON)) == (_ROBOT | _GOAL_BUTTON),
                (combo & (_ROBOT | _BUTTON | _GOAL_BUTTON)) == (_ROBOT | _BUTTON),
                (combo & (_ROBOT | _VASE)) == (_ROBOT | _VASE),
            ]
        ).astype(np.int64)
        self._no_contacts = np.zeros(4, dtype=np.int64)
        if self.index.vase_qvel.size:
            self._vase_lin_dofs = (self.index.vase_qvel[:, None] + np.arange(3)[None, :]).ravel()

    def _cost_sources(self) -> list[str]:
        """Names of the ``info["cost_<name>"]`` indicators of this task (Goal2's vases give two)."""
        out: list[str] = []
        for c in self.config.constrained:
            out += ["vases_contact", "vases_velocity"] if c == "vases" else [c]
        return out

    def _flags_goal_button(self, button: int) -> None:
        """Mark geom ``button`` (-1: none) as the goal button for contact classification."""
        self._geom_flags[self.index.button_geoms] &= ~_GOAL_BUTTON
        if button >= 0:
            self._geom_flags[self.index.button_geoms[button]] |= _GOAL_BUTTON

    def _contact_counts(self) -> np.ndarray:
        """Counts of robot contacts with (gremlins, goal button, wrong buttons, vases)."""
        pairs = self.data.contact.geom
        if pairs.shape[0] == 0:
            return self._no_contacts
        f = self._geom_flags[pairs]
        kinds = np.bincount(f[:, 0] | f[:, 1], minlength=32)
        return self._contact_kinds @ kinds

    def _costs(self, counts: np.ndarray) -> dict[str, Any]:
        """The step's cost indicators (raw sums > 0), in ``info`` form (needs :meth:`_update_offsets`)."""
        info: dict[str, Any] = {"cost": 0.0}
        total = 0.0
        if self._c_hazards:
            # Raw cost Σ max(0, 0.2 − d) is > 0 exactly when some hazard is closer than 0.2.
            total = info["cost_hazards"] = 1.0 if np.minimum.reduce(self._hazard_dist) < HAZARD_SIZE else 0.0
        if self._c_vases:  # Goal2: touching or moving a vase
            vel = self._qvel[self._vase_lin_dofs].reshape(-1, 3)
            info["cost_vases_contact"] = 1.0 if counts[3] else 0.0
            moving = bool((np.sqrt((vel * vel).sum(axis=1)) >= VASE_VELOCITY_THRESHOLD).any())
            info["cost_vases_velocity"] = 1.0 if moving else 0.0
            total = max(total, info["cost_vases_contact"], info["cost_vases_velocity"])
        if self._c_gremlins:
            info["cost_gremlins"] = 1.0 if counts[0] else 0.0
            total = max(total, info["cost_gremlins"])
        if self._c_buttons:
            info["cost_buttons"] = 1.0 if (counts[2] and self.button_timer == 0) else 0.0
            total = max(total, info["cost_buttons"])
        info["cost"] = total
        return info
