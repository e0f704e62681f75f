# The vehicle flown by LSTS DUNE's simulated LAUV: the DUNE bridge as the frontseat (it starts
# DUNE itself), our payload simulator for the multibeam, and the whole backseat as usual.
# `auv run --frontseat dune` uses it, inside a private network namespace: DUNE broadcasts.
vehicle: auv1
router: {listen: ["tcp/127.0.0.1:7447"]}
clock: sim
log_level: info
services:
  - name: planner
    service: planner
    params: {workers: 1}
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
  - name: payload
    service: payload
  - name: frontseat           # last: the backseat is up before the vehicle dives
    service: dune
    ends_launch: true         # the mission is over when the vehicle is back on the surface
    restart: never
    stop_timeout_s: 15        # it stops DUNE first
