"""Co-simulation chains: SSP systems of cvfmu FMUs (:mod:`.ssp`) and the engines that run
them (:mod:`.engines`: fmpy, libcosim, ecos)."""
