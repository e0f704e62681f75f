"""The mission handler: keeps control at handover, turns detections into inspection passes
and gap-filling lanes, asks the planner for the way between them and hands paths to the
follower; then tells the frontseat the mission is done."""
