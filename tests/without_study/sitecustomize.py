"""Run by every Python process the tests start with BLOCKS_WITHOUT_STUDY=1 (tests/conftest.py
puts this folder first on their PYTHONPATH): the study is absent from those processes too, so
that a test starting ``blocks`` on a paper diagram fails there as it would in-process."""
import study_absent

study_absent.keep_the_study_out()
