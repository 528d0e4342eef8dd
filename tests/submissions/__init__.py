"""Planted bugs and alternative correct implementations, one module per assignment.

Each module holds
    BUGS = {name: (grade ids that must lose their points, {function name: buggy source})}
    ALTERNATIVES = {name: {function name: correct source written differently}}
The pipeline tests grade a submission made of the reference answers with these substituted.
"""
