"""The recovery mission's scenarios: the SSD folders beside this file, and their report (report.py)."""
