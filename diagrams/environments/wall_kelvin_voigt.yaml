# A stiff wall above the slave's starting tip: the line y = 0.485 m, free space below
# (normal pointing down). Kelvin-Voigt contact with the paper's effective stiffness
# of about 33 kN/m; 300 N s/m damping settles a hard contact in a few bounces.
# The wall never pulls.
type: Wall
parameters:
  law: kelvin_voigt
  point: [0.0, 0.485]
  normal: [0.0, -1.0]
  stiffness: 3.3e4
  damping: 300.0
