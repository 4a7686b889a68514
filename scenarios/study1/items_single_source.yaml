# Study 1, items, single source (spec section 6): a Gaussian cluster (sigma 0.5 m) of at most
# 35 items, at least 5 robot radii (0.425 m) apart, 6.5 m from the nest, regenerating with
# probability rate_per_s each second (the study uses 0.1, 0.5 and 1.0 items/s: override with
# --set sources[0].rate_per_s=R). 75 marXbots (the study: 5 to 23 robots per metre of path,
# --set robots.count=N) doing the exploitation task of spec 3.4 with social odometry, 20 min.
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
    rate_per_s: 0.5
    infinite: false
    item_radius_m: 0.05
controller:
  name: social_odometry_items
  params:
    aggregation: wa
    items_spread_sigma_m: 0.5
comm:
  occlusion: true
