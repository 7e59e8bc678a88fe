"""Vehicle physics: rigid body (6-DOF quad, 1-DOF see-saw rigs), motor/ESC/battery, rotor aerodynamics.

All compiled functions are plain scalar numba code over float64 arrays whose layouts are in
`sitl.physics.layout`; `sitl.physics.vehicle` builds those arrays from the parameter files.
"""
