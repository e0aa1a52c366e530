"""``qcusd render``: a shot's frames through :mod:`qcusd.pipeline` as a batch (:mod:`qcusd.batch`).

Every input is checked (the whole shot is read and validated) before anything is written. One
frame renders in-process by default; more frames go to a local process pool (one worker per
core), or to Dask with ``scheduler`` / ``dask_local``.
"""

from __future__ import annotations

from .batch import BatchOptions, run_batch
from .colour import OutputColour
from .batch.progress import Progress  # noqa: F401  (re-exported)


def render_shot(path: str, *, out_dir: str | None = None, frames: str | None = None, spp: int | None = None,
                compression: str = "dwaa", preview: bool = True, progress: bool = True, out=None,
                workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None,
                resume: bool = False, retries: int = 1, in_process: bool = False, chunk: int | None = None,
                err=None, allow_absolute_output: bool = False, working_space: str | None = None,
                preview_view: str | None = None) -> int:
    """The ``qcusd render`` command: 0 when every frame is complete, 1 when some failed.
    ``working_space``: the EXR's scene-linear OCIO space (None: linear Rec.709);
    ``preview_view``: "DISPLAY/VIEW" of the OCIO config for the preview (None: the plate's space);
    both None: the shot's render settings say."""
    OutputColour.from_options(working_space, preview_view)  # the options checked before anything is read
    opts = BatchOptions(out_dir=out_dir, frames=frames, spp=spp, compression=compression, preview=preview,
                        resume=resume, retries=retries, workers=workers, scheduler=scheduler,
                        dask_local=dask_local, in_process=in_process, chunk=chunk, progress=progress,
                        allow_absolute_output=allow_absolute_output, working_space=working_space,
                        preview_view=preview_view)
    return run_batch(path, opts, out=out, err=err)
