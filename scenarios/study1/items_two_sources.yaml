# Study 1, items, two sources (spec section 6): Gaussian clusters (sigma 0.5 m, at most 35
# items 0.425 m apart) at 5 m regenerating at 0.1 items/s (sources[0]) and at 8 m at 1.0 items/s
# (sources[1]); the other distance x rate combinations by --set sources[k].distance_m / rate_per_s.
# The angle between the sources is drawn from the seed in [pi/3, pi] (as in the painted
# two-source experiment; the study does not give it here). 75 marXbots, exploitation task of
# spec 3.4 with social odometry, 20 min.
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
    distance_m: 5
    angle_rad: 0
    radius_m: 0.5
    spread_sigma_m: 0.5
    min_spacing_m: 0.425
    max_items: 35
    initial_items: -1
    rate_per_s: 0.1
    infinite: false
    item_radius_m: 0.05
  - type: items
    distance_m: 8
    angle_rad: [1.0471975511965976, 3.141592653589793]
    radius_m: 0.5
    spread_sigma_m: 0.5
    min_spacing_m: 0.425
    max_items: 35
    initial_items: -1
    rate_per_s: 1.0
    infinite: false
    item_radius_m: 0.05
controller:
  name: social_odometry_items
  params:
    aggregation: wa
    items_spread_sigma_m: 0.5
comm:
  occlusion: true
