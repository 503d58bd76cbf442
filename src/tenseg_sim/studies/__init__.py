"""Studies over many runs: sweeps, comparisons, the success benchmark's cases, random scenarios, statistics.

Modules: :mod:`.sweep`, :mod:`.sweep_plots`, :mod:`.compare`, :mod:`.benchmark`, :mod:`.random_scenario`,
:mod:`.generators`, :mod:`.stats`.

Documentation: *Sweeps and studies* (``docs/sweeps.md``).
"""
