"""OpenIGTLink input: one device's TRANSFORM/POSITION messages (PlusServer, 3D Slicer) as tracker readings."""
