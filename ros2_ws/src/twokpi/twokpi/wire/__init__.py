"""The fixed-layout streams of the control chain as serialized CDR, read and written in place."""
