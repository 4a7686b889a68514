# Study 1, density experiment (spec section 6): one painted source, N marXbots doing the
# navigation task of spec 3.3 with social odometry, 20 min. The study draws the source distance
# in [3, 8] m and sets N = density x distance (2 to 40 robots per metre, N in [6, 320]); sweep
# with --set sources[0].distance_m=D --set robots.count=N, and the mechanism with
# --set controller.params.aggregation=hs|rs|wa|pi (the study compares HS, RS, WA and PI).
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
    distance_m: 5
    angle_rad: 0
    radius_m: 0.5
controller:
  name: social_odometry_navigation
  params:
    aggregation: wa
comm:
  occlusion: true
