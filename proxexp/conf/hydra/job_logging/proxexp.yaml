# proxexp's logging (proxexp/logs.py): every message on the terminal and, as the same plain
# lines naming the job, in the run folder's proxexp.log. On a terminal outside a sweep a rich
# handler draws the lines (with a progress bar); in a sweep's workers or without a terminal
# the terminal gets the plain lines, since jobs share it and a pipe cannot redraw a bar.
version: 1
formatters:
  job:
    (): proxexp.logs.JobFormatter
    run_dir: ${hydra.runtime.output_dir}
handlers:
  console:
    (): proxexp.logs.console_handler
    run_dir: ${hydra.runtime.output_dir}
    mode: ${hydra.mode}
  file:
    class: logging.FileHandler
    formatter: job
    filename: ${hydra.runtime.output_dir}/proxexp.log
root:
  level: INFO
  handlers: [console, file]
disable_existing_loggers: false
