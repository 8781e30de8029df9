"""The engine: the matrix method and nothing else.

:mod:`.model` is the interface every mechanism implements (M, f, A, b, G, g, gamma, Phi),
:mod:`.rank` the rank decision the violation measure and the imposition share,
:mod:`.methods` the constraint methods (none, Baumgarte, the paper's re-imposition,
elimination), :mod:`.integrators` the integrators, :mod:`.input_signals` inputs as functions
of time and :mod:`.simulation` one mechanism stepped to a target time. The engine knows no
mechanism by name and no FMI: those layers sit above it.
"""
