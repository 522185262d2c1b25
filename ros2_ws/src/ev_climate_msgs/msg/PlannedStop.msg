# One announced stop of the door schedule (V2X / dispatch preview).
float64 time_s                        # expected opening time, simulated time from the start of the run [s]
uint8 section                         # door section that will open, 1..4 [-]
uint8 passengers_boarding             # persons expected to board there [-]
