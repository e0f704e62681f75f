"""The Foxglove bridge: the live vehicle in Foxglove or Lichtblick."""
