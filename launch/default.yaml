# The default vehicle: the simulated frontseat and the whole backseat, each its own process.
# `auv run` fills in the scenario, the speed and each service's mission settings; the rest is
# as written here.
vehicle: auv1
router: {listen: ["tcp/127.0.0.1:7447"]}
clock: sim
log_level: info
services:
  - name: planner
    service: planner
    params: {workers: 1}
    # Heavy computation yields to the control loops, but only a little: at 10 a loaded host's
    # busy programs got ten times its share, and a detection took minutes.
    nice: 3
  - name: detector
    service: detector
    nice: 3
  - name: follower
    service: follower
    params: {lookahead_m: 25.0}
  - name: mission
    service: mission
    params: {plan_budget_s: 1.0}
  - name: frontseat           # last: the backseat is up before the vehicle dives
    service: frontseat
    ends_launch: true         # the mission is over when the vehicle is back on the surface
    restart: never
