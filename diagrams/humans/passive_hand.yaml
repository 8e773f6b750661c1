# A hand that only holds: 0.5 kg on a 200 N/m, 5 N s/m arm about its rest point,
# gripping the tip through a 5 kN/m, 20 N s/m grip. Passive: it can only give back
# what it stored. Rest point 20 mm above the start pulls the tip up gently.
type: PassiveHand
parameters:
  mass: 0.5
  stiffness: 200.0
  damping: 5.0
  grip_stiffness: 5000.0
  grip_damping: 20.0
  start: [0.1436, 0.1811]
  rest: [0.1436, 0.2011]
