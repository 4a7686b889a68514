# Study 3, category game (spec sections 5.2 and 8): the foraging set-up with P_sigma = 0 (robots
# never change source), categories of radius r0 = 0.3 m, P_s = 0.001 per step. The run ends when
# every robot holds one category per source with one word each, the same word for a source across
# the swarm (stop_at_convergence), or at 12000 s.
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
    game: category
    r0_m: 0.3
    p_speak: 0.001
    p_recruit: 0.7
    p_inhibit: 0.0
    p_go_home: 0.001
    blind_s: 200
    force: none
    stop_at_convergence: true
comm:
  occlusion: true
