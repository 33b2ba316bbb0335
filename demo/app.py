"""Start the browser demo (the same as ``ems demo``): python demo/app.py [--host H] [--port P] [--share]."""
import sys

from ems.demo import main

if __name__ == "__main__":
    sys.exit(main())
