"""The physics of the feed drive, once: pure SI functions, one module per physical object.

``beam``       Euler-Bernoulli roots for the four mountings, lateral frequencies, whirl
               (critical) speeds, unbalance forcing and whirl amplitude;
``catalogue``  THK / MISUMI permissible speed, DN limit, catalogue buckling load;
``screw``      inertia, mass, axial stiffness against nut position, springs in series,
               Euler buckling and yield loads, the axial chain and the drive line;
``torsion``    torsional modes of rotor + coupling + screw + reflected carriage;
``stepper``    peak static torque, small-signal stiffness ``N_r (T_pk -/+ 4 T_d)``,
               natural frequency, torque constant from the two-phase holding torque;
``bearing``    rolling-bearing frictional moments;
``materials``  steel E, rho and G.

Both the simulator (:mod:`vibelab.drive`) and the predictions
(:mod:`vibelab.modal.predict`) import these; this package imports nothing of vibelab's
but its errors, the shared argument checks (:mod:`vibelab._validation`) and the rpm
constant (:data:`vibelab.units.RAD_S_PER_RPM`).
"""

from . import beam, bearing, catalogue, materials, screw, stepper, torsion

__all__ = ["beam", "bearing", "catalogue", "materials", "screw", "stepper", "torsion"]
