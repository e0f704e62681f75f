# A small, quick mission for tests and tries: one box on a flat seabed, one lane left out.
name: small-box
seed: 11
start: [-40.0, 30.0]
vehicle: {speed: 1.5, min_turn_radius: 15.0, max_vertical_speed: 0.3, min_altitude: 4.0,
          max_depth: 100.0}
seabed: {depth: 35.0, slope: [0.0, 0.0], roughness: 0.05}
targets:
  - {kind: box, center: [90.0, 60.0], size: [10.0, 6.0, 2.5], yaw: 60.0}
survey:
  area: [[0.0, 0.0], [0.0, 240.0], [180.0, 240.0], [180.0, 0.0]]
  depth: 8.0
  lane_spacing: 80.0
  lane_heading: 0.0
  skip_lanes: [1]
multibeam: {beams: 256, swath: 120.0, max_range: 150.0, rate: 2.0, noise: 0.05}
frontseat: {handover_deadline: 10.0, setpoint_timeout: 3.0, mission_timeout: 3000.0,
            loiter_radius: 25.0}
inspection: {target_clearance: 12.0, min_target_height: 0.5, gap_cell: 5.0, min_soundings: 1}
