"""``python -m styletex_usd``: the command line without the ``styletex-usd`` script on PATH.

A farm task's ``argv`` starts with the planning interpreter and this module, so it runs from any
shell or ``subprocess`` on a node with the same install, whatever that node's PATH holds.
"""

from styletex_usd.cli.main import main

if __name__ == "__main__":
    main()
