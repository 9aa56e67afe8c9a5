"""The one table of attack defaults, read by every front end: the CLI (``advgrasp attack``), suites
(``[[attacks]]`` and ``[simulation]``) and the pytest plugin (``advgrasp.attack``).

Where a front end must differ it says so here and in its help: the pytest plugin's attacks default
to :data:`PLUGIN_ITERATIONS` evaluations, because a robustness suite runs an attack per test case
and must stay a test, not a study; its ``--advgrasp-quick`` look caps them at
:data:`QUICK_ITERATIONS` and the physics stage at :data:`QUICK_PHYSICS_STAGE` (a stage sized for a
2000-evaluation search costs five times a 30-evaluation one); and it plans again on the
adversarial object only with an installed generator (a conftest's own planner cannot be found
again by name).
"""

from __future__ import annotations

from dataclasses import dataclass

# the simulators that can try the grasps (``--engine``), listed with the engines' settings
from harness.simulation.settings import DEFAULT_ENGINE, ENGINES  # noqa: F401

from .physics_stage import PhysicsStageSettings


@dataclass(frozen=True)
class AttackDefaults:
    """What an attack does unless told otherwise.

    iterations : objective evaluations of the search
    replan : let the grasps' generator plan again on the adversarial object
    trials : try the attacked grasps in the simulator on the original and the adversarial object
    trial_force_factor : those trials close at this multiple of each grasp's MinGF on the
        original, capped at the gripper's F_max (both objects at the same force, so that they
        differ by the attack alone): 1.5, the force that held with a 50% margin, so that a grasp
        the attack breaks needs more than half as much force again (at F_max most grasps hold
        whatever the attack does); ``None``: at the gripper's F_max
    engine : the simulator that runs the trials (one of :data:`ENGINES`; PyBullet, at its
        converged setting, unless told otherwise)
    contacts : the contact model grasps are scored with (:mod:`harness.settling`): ``settled``
        (the real pads, the object free to settle) or ``fixed`` (the first touch, the AdvGrasp
        paper's)
    physics_stage : after the analytic search, score its best candidates by simulated trials
        and refine the best (:mod:`attacks.physics_stage`; needs the trials)
    """

    iterations: int = 2000
    replan: bool = True
    trials: bool = True
    trial_force_factor: float | None = 1.5
    engine: str = DEFAULT_ENGINE
    contacts: str = "settled"
    physics_stage: bool = True


DEFAULTS = AttackDefaults()
#: the pytest plugin's budget of evaluations per attack (module docstring), and its quick cap
PLUGIN_ITERATIONS = 200
QUICK_ITERATIONS = 30
QUICK_PHYSICS_STAGE = PhysicsStageSettings(candidates=2, rounds=3)
