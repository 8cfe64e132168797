# a run's options
fingers: 4
hand: radial4
points: 1442
serial: true
max-speed: 0.1
objects: [teddy, bottle]
