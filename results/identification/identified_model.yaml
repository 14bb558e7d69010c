model: lumped
method: least squares
parameters:
  arm_inertia: 0.03609097976094922
  platform_mass: 0.17504104004787985
  gravity_moment: 0.13238860734618532
  viscous: -4.01603784906894e-05
  coulomb: 2.8133984821562427e-06
estimation_cost_eq17: 5.140821652393293e-05
