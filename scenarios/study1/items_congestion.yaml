# Study 1, items, congestion (spec section 6): the single source of items_single_source.yaml
# (6.5 m, sigma 0.5 m, at most 35 items 0.425 m apart) with infinite quality -- a grabbed item
# is replaced at once -- so that retrieval is limited only by the robots and their congestion.
# Sweep the density (the study: 5 to 23 robots per metre of path, N = 33 to 150) with
# --set robots.count=N; 75 marXbots by default, exploitation task of spec 3.4, 20 min.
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
  - type: items
    distance_m: 6.5
    angle_rad: 0
    radius_m: 0.5
    spread_sigma_m: 0.5
    min_spacing_m: 0.425
    max_items: 35
    initial_items: -1
    rate_per_s: 1.0
    infinite: true
    item_radius_m: 0.05
controller:
  name: social_odometry_items
  params:
    aggregation: wa
    items_spread_sigma_m: 0.5
comm:
  occlusion: true
