"""A run as a Rerun recording: what it holds (:mod:`.content`), how a run folder gives it
(:mod:`.folder`), how it is written (:mod:`.writer`) and read back (:mod:`.readback`).

Nothing here imports pybullet; ``rerun`` is imported only by the writer and the reader, when
they are called, so a run without a recording never loads it.
"""
