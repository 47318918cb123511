"""Controllers that drive the plant: the paper's QP controller and learned policies.

Empty until the controller issue (#3) and the training issue (#5) land; kept as a package so
the layout of the design card (oculomotor_env/, agents/, training/) is installed from day one.
"""
