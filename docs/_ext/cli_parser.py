"""The ``blocks`` command's parser, for sphinx-argparse (the CLI reference is generated from it)."""
from blocks.cli import _parser


def parser():
    return _parser([])
