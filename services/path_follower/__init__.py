"""The path follower: flies paths with integral line-of-sight guidance, crabbing against the
current its navigation measures, and sends setpoints."""
