"""What any frontseat of ours is, whoever flies the vehicle: the frontseat protocol (`modes`),
the envelope, the programmed survey, the flight record and the parameters a frontseat service
takes. Both frontseats import it: our simulated one (`sim_frontseat`) and DUNE's bridge
(`dune_frontseat`); it imports nothing else of `sim_frontseat`, so the bridge never loads the
simulator's physics."""
