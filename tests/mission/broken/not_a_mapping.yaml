# broken: a list instead of a mission
# expect:  | must be a YAML mapping
- name: a
- name: b
