"""One module per ``cosim`` sub-command; each defines ``add_parser(subparsers)``.

``add_parser`` registers the sub-command's options on an ``argparse`` sub-parser and sets
``func`` (a callable taking the parsed namespace and returning the exit status).
"""
