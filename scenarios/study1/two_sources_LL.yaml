# Study 1, two sources, condition LL (spec section 6): painted sources at 8 m (sources[0]) and
# 8 m (sources[1]) from the nest, 75 marXbots doing the navigation task of spec 3.3 with social
# odometry, 20 min (the study runs 1000 trials per condition). The angle between the sources is
# drawn from the seed in [pi/3, pi]: sources[0] lies at angle 0 and sources[1] at an angle drawn
# in that range (the resolved scenario holds the drawn value). Measures: robots committed to each
# source over time, round trips, switches. Mechanism: --set controller.params.aggregation=...
seed: 1
duration_s: 1200
robots:
  kind: marxbot
  count: 75
  wheel_noise: true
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
sources:
  - type: painted
    distance_m: 8
    angle_rad: 0
    radius_m: 0.5
  - type: painted
    distance_m: 8
    angle_rad: [1.0471975511965976, 3.141592653589793]
    radius_m: 0.5
controller:
  name: social_odometry_navigation
  params:
    aggregation: wa
comm:
  occlusion: true
