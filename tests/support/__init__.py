"""What the tests share besides conftest's fixtures: the C hosts' driver, independent references, readers.

``c_host`` builds and runs the project's C host (``tests/host``); ``fmi_probe`` calls an FMU's FMI
functions directly (a careless host); ``lane_change_by_hand`` rides the lane change on fmpy alone;
``closed_loop`` is the monolithic closed loop (no FMI); ``meijaard_closed_form`` and
``paper_kinematics`` are the papers' formulas derived anew; ``ride_page_data`` reads a run's page back.
"""
