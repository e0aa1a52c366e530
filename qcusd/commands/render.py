"""``qcusd render SHOT``: frames to multi-layer EXR + preview (see :mod:`qcusd.render`)."""


def register(sub) -> None:
    p = sub.add_parser("render", help="render a shot's frames to multi-layer EXR + preview PNG")
    p.add_argument("shot", help="the shot's USD file")
    p.add_argument("-o", "--output", default=None, help="output folder (default: ./out/<shot>)")
    p.add_argument("--frames", default=None, help="frames: 'A-B', 'A-BxS', 'A,B,C' (default: the stage's range)")
    p.add_argument("--spp", type=int, default=None, help="object samples per pixel (overrides qc:render:spp)")
    p.add_argument("--compression", default="dwaa", help="EXR compression (default: dwaa)")
    p.add_argument("--no-preview", action="store_true", help="do not write the 8-bit preview PNG")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    backend = p.add_mutually_exclusive_group()
    backend.add_argument("--workers", type=int, default=None, metavar="N",
                         help="local worker processes (default: one per core; one frame renders in-process)")
    backend.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                         help="render on the Dask distributed cluster of this scheduler")
    backend.add_argument("--dask-local", type=int, default=None, metavar="N",
                         help="start a Dask LocalCluster of N worker processes for the batch")
    p.add_argument("--resume", action="store_true",
                   help="skip frames whose complete outputs (sidecar and checksums) match; render the rest")
    p.add_argument("--retries", type=int, default=1, metavar="N",
                   help="retry a failing frame up to N times (default: 1)")
    p.add_argument("--chunk", type=int, default=None, metavar="N",
                   help="frames per task (default: from the frame and worker counts)")
    p.add_argument("--allow-absolute-output", action="store_true",
                   help="let the shot's RenderProduct names resolve outside the output folder (absolute "
                        "paths, '..'); by default a render writes only inside -o")
    p.add_argument("--working-space", default=None, metavar="NAME",
                   help="OCIO scene-linear colour space of the EXR's colour layers (default: "
                        "'Linear Rec.709 (sRGB)'; e.g. ACEScg)")
    p.add_argument("--preview-view", default=None, metavar="DISPLAY/VIEW",
                   help="write the preview through this OCIO display and view (default: in the plate's own "
                        "colour space, e.g. 'sRGB - Display/ACES 2.0 - SDR 100 nits (Rec.709)')")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..render import render_shot

    return render_shot(args.shot, out_dir=args.output, frames=args.frames, spp=args.spp,
                       compression=args.compression, preview=not args.no_preview, progress=not args.quiet,
                       workers=args.workers, scheduler=args.scheduler, dask_local=args.dask_local,
                       resume=args.resume, retries=args.retries, chunk=args.chunk,
                       allow_absolute_output=args.allow_absolute_output, working_space=args.working_space,
                       preview_view=args.preview_view)
