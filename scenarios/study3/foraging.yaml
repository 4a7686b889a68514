# Study 3, foraging alone (spec sections 5 and 8): 50 e-pucks start in a 0.8 m square on the
# nest (radius 0.3 m) of an open plane; two painted sources A = sources[0] and B = sources[1]
# (radius 0.3 m) at 2.5 m on opposite sides. The painted-area NSS foraging of spec 4: the first
# 200 s a blind walk, then recruitment P_rho = 0.7 and cross-inhibition P_sigma = 0.7 (strong;
# weak: --set controller.params.p_inhibit=0.1), uncommitted robots head home with probability
# 0.001 per step. No naming game, so nothing converges: the run lasts duration_s.
# Wheel noise is off and robots start knowing the nest (nest_known_at_start); the e-pucks' long-
# range avoidance reaches 0.3 m (avoidance_range_m): why, in docs/study3.md.
seed: 1
duration_s: 12000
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
    p_recruit: 0.7
    p_inhibit: 0.7
    p_go_home: 0.001
    blind_s: 200
    force: none
comm:
  occlusion: true
