"""The ADCS application's stages, in the order the rate groups run them (docs/adcs-pipeline.md):
inputs -> estimation -> FDIR and mode -> attitude / magnetic control -> the wheel and coil command
owners, handing each other the records of ``records``."""
