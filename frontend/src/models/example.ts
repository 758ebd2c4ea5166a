// "New from example": the mass-spring-damper of the own-system issue, a declared model with
// an unknown stiffness carried as a state with zero dynamics (so a filter estimates it).
export const MASS_SPRING = `name: mass_spring                 # registry name, ^[a-z][a-z0-9_]*$
title: Mass-spring-damper with unknown stiffness
default_Ts: 0.01
states:                           # name, unit, optional lower/upper/nominal/description
  - {name: x, unit: m}
  - {name: v, unit: m/s}
  - {name: k, unit: N/m, lower: 0, nominal: 100, description: "stiffness (augmented parameter)"}
inputs:
  - {name: F, unit: N}
outputs:
  - {name: x_meas, unit: m}
params:
  m: {value: 1.0, unit: kg}
  c: {value: 0.5, unit: N s/m}
rhs:                              # continuous time, one expression per state
  x: v                            # (or \`step:\` giving x+ for a discrete model)
  v: (F - c*v - k*x)/m
  k: 0
output:
  x_meas: x
`;
