"""Networks of many turbines and many buses: elements and network files, load flow, the
nodal admittance with the multi-bus generalized Nyquist criterion, closed-loop poles and
bus/turbine participation, and the network's state space (docs/networks.md).

Modules: :mod:`~dfiglab.network.elements` (what a network is), :mod:`~dfiglab.network.netfile`
(TOML, ``--set``), :mod:`~dfiglab.network.loadflow`, :mod:`~dfiglab.network.nodal`
(frequency-domain stacks), :mod:`~dfiglab.network.stability` (GNC, poles, participation),
:mod:`~dfiglab.network.statespace` (descriptor model, eigenvalues),
:mod:`~dfiglab.network.measured` (measured / tabulated devices at buses),
:mod:`~dfiglab.network.data_verdict` (band, margins, axis mode, passivity of a network), and
:mod:`~dfiglab.network.templates` (the files ``dfiglab network init`` writes).
"""
