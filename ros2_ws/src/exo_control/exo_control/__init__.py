"""
Joint controllers of the exoskeleton.

TDE-iPI (MFC), NFTSMC and adaptive MFANFTSMC joint controllers, the in-process paper experiment,
and the MCAP bag module.
"""
