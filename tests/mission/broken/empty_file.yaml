# broken: nothing in it
# expect:  | must be a YAML mapping

