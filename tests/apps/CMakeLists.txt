# Command-line tests run the real `bumpless` executable.
