"""Judging runs from their data: phases of a manoeuvre and the success criteria."""
