# Study 1, several sources, condition LLL (spec section 6): M painted sources around the
# nest, pi/M apart, all long (8 m).
# 75 marXbots doing the navigation task of spec 3.3 with social odometry, 20 min (the study
# runs 250 trials per condition). M = sources_count is drawn from the seed in [3, 6] (fix it
# with --set sources_count=4); the sources list is padded to M entries by repeating its last
# entry, and source k lies at angle k pi / M (sources[0] at angle 0). Measure: the share of
# robots on each path (committed_source_k in timeseries.csv, committed_final), ranked.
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
sources_count: [3, 6]
sources:
  - type: painted
    distance_m: 8
    angle_rad: 0
    radius_m: 0.5
controller:
  name: social_odometry_navigation
  params:
    aggregation: wa
comm:
  occlusion: true
