"""placeholder"""
def register(subparsers, parent):
    pass
