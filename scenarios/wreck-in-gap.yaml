# A wreck hiding in the strip a skipped lane leaves: the survey cannot see it, the fill lane
# flies over it, and detection going on after the handover must find and inspect it. A
# cylinder in plain view is found in the survey as usual.
name: wreck-in-gap
seed: 23
start: [-30.0, 35.0]
vehicle: {speed: 1.5, min_turn_radius: 15.0, max_vertical_speed: 0.3, min_altitude: 4.0,
          max_depth: 100.0}
seabed:
  depth: 40.0
  slope: [0.005, -0.004]
  hills:
    - {center: [150.0, 230.0], height: 4.0, sigma: 40.0}
  roughness: 0.06
targets:
  # 20 x 8 x 5 m, along the skipped lane (east 105 m), whose neighbours' swaths end 18 m
  # either side of it.
  - {kind: box, center: [100.0, 105.0], size: [20.0, 8.0, 5.0], yaw: 5.0}
  - {kind: cylinder, center: [150.0, 40.0], radius: 1.5, height: 2.0}
survey:
  area: [[0.0, 0.0], [0.0, 280.0], [200.0, 280.0], [200.0, 0.0]]
  depth: 10.0
  lane_spacing: 70.0
  lane_heading: 0.0
  skip_lanes: [1]
multibeam: {beams: 256, swath: 120.0, max_range: 150.0, rate: 2.0, noise: 0.05}
frontseat: {handover_deadline: 10.0, setpoint_timeout: 3.0, mission_timeout: 4000.0,
            loiter_radius: 25.0}
inspection: {target_clearance: 15.0, min_target_height: 0.5, gap_cell: 5.0, min_soundings: 1}
