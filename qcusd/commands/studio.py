"""``qcusd studio SHOT``: the authoring tools on the photograph, in the browser (qcusd.studio)."""


def register(sub) -> None:
    p = sub.add_parser("studio", help="author a shot on its photograph in the browser (local server)",
                       description="Serve the shot's authoring tools on a local web page; prints the page's URL, "
                                   "which carries a random token every request needs. Edits are written "
                                   "into SHOT in place, through the same code as the other commands.")
    p.add_argument("shot", nargs="?", default=None, help="the shot's USD file (edited in place)")
    p.add_argument("--new", default=None, metavar="PLATE",
                   help="start a new shot from a photograph: writes shot.usda beside it, then serves it")
    p.add_argument("--port", type=int, default=8765, help="TCP port (default 8765; 0 picks a free one)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: only this machine; the token guards any other)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..exceptions import StudioError
    from ..studio.server import new_shot, serve

    if (args.shot is None) == (args.new is None):
        raise StudioError("qcusd studio: expected SHOT.usda or --new PLATE (one of them)")
    if not 0 <= args.port <= 65535:
        raise StudioError(f"--port {args.port}: expected 0…65535")
    shot = new_shot(args.new) if args.new else args.shot
    return serve(shot, host=args.host, port=args.port)
