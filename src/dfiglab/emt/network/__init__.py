"""Time-domain (EMT) simulation of a network: many turbines, each with its own states and
controller, the network's branches, capacitors and sources in one numba kernel
(docs/networks.md, "Time domain").

``layout`` the array slots, ``kernel`` the numba time loop, ``assembly`` the arrays of a
:class:`~dfiglab.network.nodal.NetworkSystem`, ``simulate`` the Python API.
"""
