# Default scenario: 50 marXbots exploring a walled disc of radius 5 m with the random-walk
# controller, each broadcasting a counter every tick so the comm model is exercised.
seed: 1
duration_s: 60
robots:
  kind: marxbot
  count: 50
  placement:
    shape: disc
    center: [0, 0]
    radius_m: 4.5
arena:
  shape: circle
  radius_m: 5
nest:
  center: [0, 0]
  radius_m: 0.5
sources:
  - type: painted
    distance_m: 3
    angle_rad: 0
    radius_m: 0.5
controller:
  name: random_walk
  params:
    broadcast: true
comm:
  occlusion: true
  collisions: none
