"""Scene records, dataset formats (Omni3D-style JSON, MCAP bags), SynthRooms and the torch Dataset."""
