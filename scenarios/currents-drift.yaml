# The paper's mission in the real ocean: a 0.3 m/s current across the lanes (the vehicle
# crabs 11 degrees), a navigation that drifts about 0.3 % of the distance travelled (a 0.2 %
# speed scale error, a 0.13 degree heading bias and a 0.05 m/sqrt(s) random walk), 0.1 % of
# the soundings spikes and the sound speed 3 m/s off (a smile at the swath's edges). The
# backseat must find each target again before its pass and fill the gaps where they really are.
# Seed 8: its random walk moves the two targets 2.6 and 3.1 m between the survey and their
# passes, as it does for most seeds (for 78 % of seeds 0-299, one target or both move more than
# 2 m); the paper's seed 7 happens to move them only 1.4 and 0.6 m.
name: currents-drift
seed: 8
start: [-30.0, 0.0]
vehicle:
  speed: 1.5
  min_turn_radius: 15.0
  max_vertical_speed: 0.3
  min_altitude: 4.0
  max_depth: 100.0
seabed:
  depth: 45.0
  slope: [0.0, 0.0]
  hills:
    - {center: [150.0, 250.0], height: 5.0, sigma: 40.0}
  roughness: 0.05
targets:
  - {kind: box, center: [120.0, 180.0], size: [14.0, 12.0, 3.0], yaw: 30.0}
  - {kind: cylinder, center: [60.0, 40.0], radius: 1.0, height: 2.0}
survey:
  area: [[0.0, 0.0], [0.0, 400.0], [300.0, 400.0], [300.0, 0.0]]
  depth: 10.0
  lane_spacing: 70.0
  lane_heading: 0.0
  skip_lanes: [3]
  sonar_off: [[600.0, 660.0]]
multibeam:
  beams: 256
  swath: 120.0
  max_range: 150.0
  rate: 2.0
  noise: 0.05
  outliers: 0.001
  sound_speed_error: 3.0
frontseat:
  handover_deadline: 10.0
  setpoint_timeout: 3.0
  mission_timeout: 7200.0
  loiter_radius: 25.0
inspection:
  target_clearance: 15.0
  min_target_height: 0.5
  gap_cell: 5.0
  min_soundings: 1
ocean:
  current: [0.0, 0.3]        # across the lanes, which run north-south
navigation:
  velocity_scale_error: 0.002
  heading_bias: 0.13
  random_walk: 0.05
