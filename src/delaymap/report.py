"""Survey reports (being written by the lead): ``write_report(survey_dir) -> Path``."""
