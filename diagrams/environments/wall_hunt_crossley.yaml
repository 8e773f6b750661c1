# The same wall with Hunt-Crossley contact, f = k d^e (1 + lambda d_dot), continuous at
# first touch. k and lambda are chosen so that at 1 mm penetration the elastic force and
# the damping coefficient equal the Kelvin-Voigt wall's: k = 33 N / 0.001^1.5 and
# lambda = 300 N s/m / 33 N = 9.1 s/m.
type: Wall
parameters:
  law: hunt_crossley
  point: [0.0, 0.485]
  normal: [0.0, -1.0]
  stiffness: 1.0436e6
  exponent: 1.5
  damping: 9.1
