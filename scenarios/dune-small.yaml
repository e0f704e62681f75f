# For LSTS DUNE's simulated LAUV, which flies in real time only: three short lanes, the middle
# one left out, one box in plain view near the survey's end. About six minutes from the dive
# to the surface.
name: dune-small
seed: 31
start: [-25.0, 0.0]
origin: [41.185, -8.7062]     # where DUNE's simulated LAUV starts (lauv-simulator-1)
vehicle: {speed: 1.5, min_turn_radius: 10.0, max_vertical_speed: 0.3, min_altitude: 4.0,
          max_depth: 50.0}
seabed: {depth: 22.0, slope: [0.0, 0.0], roughness: 0.05}
targets:
  - {kind: box, center: [20.0, 70.0], size: [8.0, 4.0, 2.0], yaw: 20.0}
survey:
  area: [[0.0, -10.0], [0.0, 90.0], [45.0, 90.0], [45.0, -10.0]]
  depth: 4.0
  lane_spacing: 40.0
  lane_heading: 0.0
  skip_lanes: [1]
multibeam: {beams: 256, swath: 120.0, max_range: 100.0, rate: 2.0, noise: 0.05}
frontseat: {handover_deadline: 10.0, setpoint_timeout: 3.0, mission_timeout: 900.0,
            loiter_radius: 20.0}
inspection: {target_clearance: 8.0, min_target_height: 0.5, gap_cell: 5.0, min_soundings: 1}
