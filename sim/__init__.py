"""sim: a robosuite Baxter that sorts and stacks cubes from a world file.

Modules, in the order a run uses them:

- ``backend``   headless GL default (``MUJOCO_GL=osmesa`` unless the user chose) and quiet robosuite;
- ``scene``     the robosuite environments (``Lang2LtlSorting``, ``Lang2LtlStacking``) built from a world;
- ``layout``    seeded random worlds and export of a scene back to a world file;
- ``geometry``  geometric validation of worlds (reach, resting contact, overlaps);
- ``ik``        top-down grasp poses by damped least squares on MuJoCo Jacobians;
- ``planning``  OMPL joint-space planning with a MuJoCo validity checker;
- ``context``   what a skill sees: live physics, per-arm commands, grasp sensing;
- ``skills``    pick / place_in / place_on / place_on_table / home, each returning a ``SkillResult``;
- ``state``     the symbolic state read from physics, and the task checks;
- ``events``    arrivals and faults;
- ``session``   ``SimSession``: the stepwise interface a controller drives;
- ``executor``  ``execute_actions``: run an ACTIONS list and report;
- ``video``     offscreen mp4 and contact sheets.

Importing ``sim`` only configures the GL backend; the heavy modules load robosuite.
See ``sim/README.md``.
"""
from . import backend as _backend

_backend.configure()
