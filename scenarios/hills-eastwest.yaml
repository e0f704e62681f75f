# A sloping seabed with two hills, lanes running east-west, a box and a cylinder, one lane
# left out and a sonar-off window.
name: hills-eastwest
seed: 21
start: [0.0, -40.0]
vehicle: {speed: 1.5, min_turn_radius: 15.0, max_vertical_speed: 0.3, min_altitude: 4.0,
          max_depth: 100.0}
seabed:
  depth: 40.0
  slope: [0.02, -0.01]          # deeper to the north, shallower to the east
  hills:
    - {center: [100.0, 70.0], height: 8.0, sigma: 30.0}
    - {center: [40.0, 180.0], height: 6.0, sigma: 25.0}
  roughness: 0.08
targets:
  - {kind: box, center: [150.0, 160.0], size: [12.0, 5.0, 3.0], yaw: 110.0}
  - {kind: cylinder, center: [30.0, 90.0], radius: 1.5, height: 2.0}
survey:
  area: [[0.0, 0.0], [0.0, 220.0], [180.0, 220.0], [180.0, 0.0]]
  depth: 12.0
  lane_spacing: 60.0
  lane_heading: 90.0
  skip_lanes: [1]
  sonar_off: [[300.0, 340.0]]
multibeam: {beams: 256, swath: 120.0, max_range: 150.0, rate: 2.0, noise: 0.05}
frontseat: {handover_deadline: 10.0, setpoint_timeout: 3.0, mission_timeout: 4000.0}
inspection: {target_clearance: 12.0, min_target_height: 0.5, gap_cell: 5.0, min_soundings: 1}
