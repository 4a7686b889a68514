# Study 3, naming games (spec sections 5.1 and 8): the foraging set-up of foraging.yaml with the
# spatial minimal naming game (a robot with an empty inventory invents a word on a source;
# classic: --set controller.params.game=classic), P_s = 0.001 per step, strong cross-inhibition
# (P_rho = P_sigma = 0.7). The run ends when every robot holds the same single word
# (stop_at_convergence) or at 12000 s.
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
    game: spatial
    p_speak: 0.001
    p_recruit: 0.7
    p_inhibit: 0.7
    p_go_home: 0.001
    blind_s: 200
    force: none
    stop_at_convergence: true
comm:
  occlusion: true
