"""The FMU: what it declares, does and says about itself, for any mechanism or partner.

:mod:`.core` is the FMU's behaviour independent of the FMI version; :mod:`.fmi2` and
:mod:`.fmi3` bind it to pythonfmu and pythonfmu3; :mod:`.build` packs the Python FMUs and
completes their model descriptions (:mod:`.annotation`: the cvfmu annotation);
:mod:`.documentation` writes each FMU's page; :mod:`.cross_check` the FMI cross-check files;
:mod:`.host_env` and :mod:`.fmpy_logging` what a host process needs around an FMU.
"""
