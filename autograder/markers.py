"""The text markers that several parts of the course agree on.

nbgrader's own region markers (a solution region of an exercise cell, the hidden region of a
test cell), written by the notebook generator and read by the grading steps and the audit; and
the line that marks an output cut to its first characters, written when a notebook is graded
and read when its notes are made.
"""
SOLUTION_BEGIN, SOLUTION_END = "### BEGIN SOLUTION", "### END SOLUTION"
HIDDEN_BEGIN, HIDDEN_END = "### BEGIN HIDDEN TESTS", "### END HIDDEN TESTS"
CUT_MARK = "more characters cut ..."  # ends the line that says how much of an output was cut
# Notebook metadata key (in ``metadata.rl_course``) listing the graded answers of other
# assignments that a notebook hands out as given code: {assignment: [function names]}.
EARLIER_ANSWERS_KEY = "answers_of_other_assignments"
