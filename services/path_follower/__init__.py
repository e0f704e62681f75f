"""The path follower: flies paths with integral line-of-sight guidance, sends setpoints."""
