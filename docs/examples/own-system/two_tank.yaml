# Two cascaded tanks: a pump fills tank 1, which drains into tank 2; the outflow
# coefficient of tank 2 (a2, clogging) is unknown and estimated as a state.
name: two_tank
title: Two cascaded tanks with an unknown outlet
default_Ts: 1.0
states:
  - {name: h1, unit: m, lower: 0, nominal: 0.3, description: level of tank 1}
  - {name: h2, unit: m, lower: 0, nominal: 0.2, description: level of tank 2}
  - {name: a2, unit: m^2, lower: 0, nominal: 2.0e-4, description: outlet area of tank 2, estimated: true}
inputs:
  - {name: q, unit: m^3/s, description: pump flow}
outputs:
  - {name: level1, unit: m}
  - {name: level2, unit: m}
params:
  A1: {value: 0.05, unit: m^2, description: cross-section of tank 1}
  A2: {value: 0.05, unit: m^2, description: cross-section of tank 2}
  a1: {value: 2.0e-4, unit: m^2, description: outlet area of tank 1}
  g: {value: 9.81, unit: m/s^2}
rhs:
  h1: (q - a1*sqrt(2*g*max(h1, 1e-6)))/A1
  h2: (a1*sqrt(2*g*max(h1, 1e-6)) - a2*sqrt(2*g*max(h2, 1e-6)))/A2
  a2: 0
output:
  level1: h1
  level2: h2
