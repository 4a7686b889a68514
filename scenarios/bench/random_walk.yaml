# Benchmark workload (the issue's ARGoS comparison): 320 marXbots placed uniformly in a walled
# circle of radius 11 m, random walk with long- and short-range avoidance (24 proximity
# sensors), every robot broadcasting a 10-byte message every tick with a 0.7 m range,
# occlusion on, 10 physics sub-steps per 0.1 s tick, 60 s.
seed: 1
duration_s: 60
robots:
  kind: marxbot
  count: 320
  proximity_count: 24
  message_range_m: 0.7
  payload_bytes: 10
  placement:
    shape: disc
    center: [0, 0]
    radius_m: 10.8
arena:
  shape: circle
  radius_m: 11
nest:
  center: [0, 0]
  radius_m: 0.5
controller:
  name: random_walk
  params:
    broadcast: true
    message_bytes: 10
comm:
  occlusion: true
physics:
  substeps: 10
