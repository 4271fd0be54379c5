"""From a joint log to a guarantee: identify a perturbed UR5, build the law on what was measured, run it.

The log is simulated here (a plant nobody tells the controller about, realistic sensor noise); with a
real robot, replace it with ``idf.read_log("your_log.csv")`` (or a ROS 2 bag). About a minute.
"""

import pinrobust as pr
from pinrobust import identification as idf

nominal = pr.load_robot("ur5")

# 1. excite: a Fourier series optimised for the regressor's conditioning, within the arm's limits
design = idf.design_excitation(nominal, duration=60.0)
print(f"excitation: condition number {design.condition_number:.3g}, {design.duration:g} s")

# 2. log it on a robot that is not the URDF (masses, inertias, centres of mass, friction)
plant = pr.UncertaintySet(nominal, mass=(0.8, 1.2), inertia=(0.8, 1.2), com_offset=0.01,
                          viscous=(0.5, 2.0), coulomb=(0.5, 3.0)).sample(7)
log = idf.simulate_log(plant, design.trajectory, duration=design.duration, seed=7)

# 3. identify: a physically consistent model, friction, and a 95 % confidence set
ident = idf.identify(nominal, log, confidence=0.95)
print(ident.summary())
print("true plant inside the set:", ident.covers(plant))

# 4. the law on the identified model, with bounds proven over the set: r0 for every configuration of a
#    0.1 rad tube around the reference (Proposition 4 of docs/identification.md, ~20 s), psi_N at every state
ref = pr.Sinusoid(center=nominal.q0, amplitude=0.3, frequency=0.3)
tube = ident.tube_along(ref, duration=3.0, width=0.1)
unc = ident.bounds(region=tube)
theta = pr.tune_theta(ident.robot, 5000.0, ref, unc, psi_margin=4.0).theta
law = pr.RobustTracking(ident.robot, sigma=-4.0, omega=4.0, theta=theta, uncertainty=unc)
# the tube's r0 covers a run whose guarantee keeps it inside the tube: start on the reference, at its velocity
yd, vd, _ = ref(0.0)
guarantee = pr.Guarantee.for_controller(law, e0=0 * yd, e_dot0=0 * vd)
print(f"r0 = {unc.r0:.3g} (proven: {unc.proven}, confidence {unc.confidence:g}; for every configuration "
      f"{ident.parameter_set.r0_global()[0]:.3g}); the tube admits the guarantee: {tube.admits(guarantee)}")
res = pr.simulate(plant, law, ref, q0=yd, v0=vd, duration=3.0, dt=2e-4,
                  disturbance=ident.feedforward_disturbance)  # the identified friction, fed forward
print(f"ultimate |e| = {res.ultimate_error:.2e} rad, guaranteed {res.ultimate_bound:.2e} rad: {res.verdict}")
prior = pr.Uncertainty.from_scaling(nominal, (0.8, 1.4))  # what the URDF's owner would have declared
print(f"the a-priori ×[0.8, 1.4] set would guarantee {pr.tune_theta(nominal, 5000.0, ref, prior).delta_h:.3g} rad")
