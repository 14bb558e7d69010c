model: lumped
method: least squares
parameters:
  arm_inertia: 0.036090981078996304
  platform_mass: 0.1750410470172603
  gravity_moment: 0.13238859832164795
  viscous: -4.014661899328884e-05
  coulomb: 2.807777628923135e-06
estimation_cost_eq17: 5.141363769688822e-05
