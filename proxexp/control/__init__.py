"""Controllers that turn a state estimate into motor targets and brake states.

Modules live beside each other and are imported by name (``proxexp.control.mppi``,
``proxexp.control.brakes``, ...); nothing is imported eagerly here so that one controller's
dependencies never load with another's.
"""
