"""What a run leaves behind: the run folder (:mod:`.record`), the plots (:mod:`.plots`), the video (:mod:`.render`).

Documentation: *Running* (``docs/running.md``).
"""
