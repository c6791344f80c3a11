"""NGSIM trajectory and signal-timing schemas, declared once.

Source: NGSIM Lankershim Boulevard data dictionary (FHWA, 2007): 10 Hz frames, US units, the
position is the front centre of the vehicle. Everything inside yieldpred is SI; these
constants are the only place the US units appear.
"""

from __future__ import annotations

#: Columns of the NGSIM trajectory table, in published order.
TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "Vehicle_ID",
    "Frame_ID",
    "Total_Frames",
    "Global_Time",
    "Local_X",
    "Local_Y",
    "Global_X",
    "Global_Y",
    "v_length",
    "v_Width",
    "v_Class",
    "v_Vel",
    "v_Acc",
    "Lane_ID",
    "O_Zone",
    "D_Zone",
    "Int_ID",
    "Section_ID",
    "Direction",
    "Movement",
    "Preceding",
    "Following",
    "Space_Headway",
    "Time_Headway",
)

#: Columns of the signal-timing table yieldpred reads (one row per change of state).
SIGNAL_COLUMNS: tuple[str, ...] = ("Global_Time", "Int_ID", "Direction", "Movement", "State")
SIGNAL_STATES: tuple[str, ...] = ("G", "Y", "R")

M_PER_FT = 0.3048
FT_PER_M = 1.0 / M_PER_FT
MPS_PER_MPH = 0.44704
FRAME_PERIOD_MS = 100  # Global_Time step between frames [ms]
