# Study 3, interaction topology (spec section 8): populations locked. force: committed puts the
# robots with id below force_split (p) on source A and the others on source B, knowing nest and
# source exactly (no handshake, never inhibited); force: exploring keeps every robot on a
# correlated random walk. The measure histograms each robot's number of neighbours within
# messaging range (0.2 m) of its own population and of the other one, every tick after the 200 s
# walk. 1200 s (1000 s locked).
# Wheel noise is off and robots start knowing the nest (nest_known_at_start); the e-pucks' long-
# range avoidance reaches 0.3 m (avoidance_range_m): why, in docs/study3.md.
seed: 1
duration_s: 1200
robots:
  kind: epuck
  count: 50
  wheel_noise: false
  placement:
    shape: square
    center: [0, 0]
    side_m: 0.8
arena:
  shape: open
nest:
  center: [0, 0]
  radius_m: 0.3
sources:
  - type: painted
    distance_m: 2.5
    angle_rad: 0
    radius_m: 0.3
  - type: painted
    distance_m: 2.5
    angle_rad: 3.141592653589793
    radius_m: 0.3
controller:
  name: nss_naming
  params:
    game: none
    blind_s: 200
    force: committed
    force_split: 25
comm:
  occlusion: true
