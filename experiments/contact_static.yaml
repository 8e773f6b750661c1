# Static hard contact with accurate sensing (Lee & Li, Section VI, the start of
# Figs. 7-8): the human pushes the master up, the slave holds the wall.
# Everything is the testbed diagrams/teleop/lee_li_contact.yaml: the paper's robots,
# rho = 15, eta = 0.6, the controller at 500 Hz on 2 kHz plants, force sensors
# low-passed at 120 Hz (human side) and 50 Hz (slave side), a 33 kN/m wall.
include: ../diagrams/teleop/lee_li_contact.yaml
description: static hard contact, accurate force sensing
time: {start: 0.0, stop: 6.0, step: 0.0005}
blocks:
  wall:
    # Wall damping 60 N s/m: the contact settles within a second without delay, yet a
    # 35 ms sensing delay destabilises it (at 100 N s/m it would not).
    parameters: {damping: 60.0}
