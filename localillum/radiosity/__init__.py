"""Radiosity: the lecture's global diffuse model, precomputed on the raster side (NumPy only).

One module per job: ``patches`` (meshing), ``formfactors`` (hemicubes on ``localillum.lightview``),
``solver`` (progressive refinement and gathering), ``storage`` (vertex values, light maps and the
content-hashed cache). Only diffuse reflection is transported: k_d is the patch reflectance; the
specular term k_s and its view dependence are added by the renderer at display time.
"""
