"""The applications: the ``suspensionlab`` command line (:mod:`.cli`) and the reproduction
report of ``suspensionlab reproduce`` (:mod:`.report`).

Imports: anything below.
"""
