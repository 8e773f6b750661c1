# A human who reaches up 35 mm with the master's tip, holds, then lets go.
# The arm's impedance (300 N/m, 10 N s/m) is typical of a relaxed grip on a light
# haptic device; the moves are minimum-jerk. Waypoints are master tip positions [m]
# (the paper's master at q = (0.3, 1.2) rad has its tip at about (0.144, 0.181)).
type: IntentHuman
parameters:
  stiffness: 300.0
  damping: 10.0
  waypoints:
    - {t: 0.5, p: [0.1436, 0.1811]}
    - {t: 2.0, p: [0.1436, 0.2161]}
  phases:
    - {from: 4.0, to: 1.0e9, mode: release}
