# An L-shaped survey area with lanes at 30 degrees, three targets, a lane left out and two
# sonar-off windows.
name: l-shape
seed: 31
start: [-40.0, -20.0]
vehicle: {speed: 1.5, min_turn_radius: 15.0, max_vertical_speed: 0.3, min_altitude: 4.0,
          max_depth: 100.0}
seabed:
  depth: 38.0
  slope: [0.01, 0.01]
  hills:
    - {center: [160.0, 50.0], height: 4.0, sigma: 30.0}
  roughness: 0.05
targets:
  - {kind: box, center: [50.0, 50.0], size: [8.0, 4.0, 2.0], yaw: 20.0}
  - {kind: box, center: [170.0, 40.0], size: [15.0, 6.0, 3.5], yaw: 75.0}
  - {kind: cylinder, center: [45.0, 170.0], radius: 2.0, height: 1.5}
survey:
  area: [[0.0, 0.0], [0.0, 210.0], [90.0, 210.0], [90.0, 90.0], [210.0, 90.0], [210.0, 0.0]]
  depth: 10.0
  lane_spacing: 70.0
  lane_heading: 30.0
  skip_lanes: [2]
  sonar_off: [[250.0, 280.0], [600.0, 630.0]]
multibeam: {beams: 256, swath: 120.0, max_range: 150.0, rate: 2.0, noise: 0.05}
frontseat: {handover_deadline: 10.0, setpoint_timeout: 3.0, mission_timeout: 5000.0}
inspection: {target_clearance: 10.0, min_target_height: 0.5, gap_cell: 5.0, min_soundings: 1}
