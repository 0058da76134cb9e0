"""Fabrication export (paper appendix "Hardware design and fabrication"): printable meshes in mm,
actuator regions for tendon routing, the controller in physical time, and Voronoi-lattice infill."""
