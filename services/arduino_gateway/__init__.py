"""The Arduino gateway: one robot's serial link, arbitration of motion sources, holonomic drive.

See README.md beside this file; run `python -m services.arduino_gateway --help`.
"""
