"""The verdict of one motion's check or render, as reports, JUnit and the summary line spell it.

    OK ("ok"): as expected; FAIL ("FAIL"): frames differ from the golden set; ERROR ("error"): the
    motion could not be checked (bad input, a broken golden set)
"""

OK, FAIL, ERROR = "ok", "FAIL", "error"
