# %% [markdown]
# # Lesson 7: the spacer as it is built: rigid bodies, joints and constraint forces
#
# Lessons 1-6 were mass points and springs: work any ODE solver does.  A real spacer-damper is
# a rigid central frame with one arm per subconductor on an elastomer hinge that turns a few
# degrees and then blocks on a stop (docs/model.md §15).  In a multibody engine that is
#
# * rigid bodies (`ObjectRigidBody2D`: x, y and a rotation each) for the frame and the arms,
# * joints (`ObjectJointRevolute2D`) at every hinge and every clamp: each removes two
#   coordinates and adds two unknowns, the constraint force (a Lagrange multiplier),
# * a connector on the relative rotation for the hinge's elastomer and stop,
#
# an index-3 DAE.  This lesson (1) runs the virtual stiffness-damping test of IEC 61854 on one
# hinge: frame held, arm driven psi = Psi sin(omega t), stiffness and loss factor read off the
# drive's constraint force; (2) builds the whole quad and reads the clamp forces from the clamp
# joints' own constraint forces; (3) holds them against the reference engine, which writes the
# same spacer in minimal coordinates and gets the clamp force from Newton's law of each mass.

# %%
import math
import os

import numpy as np

from comparison import compare, simulate
from multibody.frame_solve import released_model
from multibody.hinge_test import stiffness_damping_test
from reference.frame_system import build_frame
from reference.scene import preset

T_END = float(os.environ.get("SPACER_EXAMPLE_T_END", "5"))
scene = preset("quad").with_({"ice.thickness": 0.03, "spacer.model": "frame"})
system = build_frame(scene)
print(f"hinge: K_theta = {system.hinge_stiffness:g} N m/rad, c_theta = "
      f"{system.hinge_damping:g} N m s/rad, blocks at psi_b = "
      f"{math.degrees(system.block_angle):.2f} deg (K_stop = {system.stop_stiffness:.3g} N m/rad)")

# %% [markdown]
# ## 1. The virtual stiffness-damping test
#
# `multibody.hinge_test` builds the rig in Exudyn's order: the frame held by a revolute joint
# and a coordinate constraint on its rotation, one arm on its hinge with the hinge law, and the
# drive, a coordinate constraint whose offset follows Psi sin(omega t).  The drive's force is
# the torque the test machine applies: T = J_h psi'' + K psi + c psi', so the in-phase part is
# (K - J_h omega^2) Psi and the quadrature part c omega Psi.  (A trap worth knowing: without
# numerical damping, GeneralizedAlpha's spectral radius 1.0, the index-3 constraint's velocities
# oscillate from step to step and the damper reads them; the test uses Exudyn's 0.9.)

# %%
results = {f: stiffness_damping_test(system, frequency_hz=f) for f in (0.5, 1.0, 2.0)}
print(f"{'f [Hz]':>7} {'K [N m/rad]':>12} {'tan alpha':>10} {'expected':>10}")
for f, r in results.items():
    expected = system.hinge_damping * 2 * math.pi * f / system.hinge_stiffness
    print(f"{f:7.2f} {r.stiffness:12.2f} {r.loss_factor:10.4f} {expected:10.4f}")

# %% [markdown]
# ## 2. The whole spacer: bodies, joints and what the joints carry
#
# `multibody.frame_build` (read it: it is written as the lesson's second half) adds the frame,
# the arms, the subconductor mass points with their cable ties, a revolute joint at every hinge
# and clamp, and the hinge law.  Before the release the all-iced spacer hangs at rest on its
# cables; Exudyn's static solver finds that state, and the joints' constraint forces there are
# the spacer's weight shared between the clamps.

# %%
model = released_model(system, graphics=False)
mbs = model.mbs
print(f"Exudyn system: {mbs.systemData.ODE2Size()} coordinates, "
      f"{mbs.systemData.AEsize()} constraint unknowns, "
      f"{len(model.hinge_joints)} hinges and {len(model.clamp_joints)} clamps")

# %% [markdown]
# ## 3. Run both engines, compare the clamp forces through their two routes
#
# Over the impact: the arms strike their stops and the clamp forces peak at 0.12 s.  (Exudyn
# steps the first 2.5 s at 2e-5 s: the stops ring on a ~1 kHz mode.  The whole run is
# `spacer-xcheck compare --bundle quad --set spacer.model=frame`.)

# %%
t_impact = min(T_END, 0.3)
reference = simulate(scene, engine="reference", t_end=t_impact)
multibody = simulate(scene, engine="multibody", t_end=t_impact)
judged = compare(reference, multibody)
for key in ("max_rotation_deg", "max_clamp_force_N", "max_hinge_torque_Nm",
            "max_hinge_rotation_deg"):
    print(f"{key:<26} reference {reference.metrics[key]:12.6g}   multibody "
          f"{multibody.metrics[key]:12.6g}")
print(f"engines agree within the engine bar: {judged.passed}")

# %% [markdown]
# ## Check

# %%
worst_k = max(abs(r.stiffness / system.hinge_stiffness - 1) for r in results.values())
worst_tan = max(abs(r.loss_factor / (system.hinge_damping * 2 * math.pi * f
                                     / system.hinge_stiffness) - 1)
                for f, r in results.items())
if not (worst_k < 0.01 and worst_tan < 0.01 and judged.passed):
    raise SystemExit(f"check failed: K off by {worst_k:.2%}, tan alpha by {worst_tan:.2%}, "
                     f"engines agree: {judged.passed}")
print(f"check: virtual test K_theta within {worst_k:.2%}, tan alpha within {worst_tan:.2%}; "
      f"clamp forces of both engines agree (peak {multibody.metrics['max_clamp_force_N']:.0f} N) OK")
