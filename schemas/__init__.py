"""Every message and file of auv-backseat as a pydantic model, and the table of topics.

Imports nothing else of the project: every other package depends on this one.
"""
