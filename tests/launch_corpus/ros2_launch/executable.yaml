---
launch:
  - executable:
      cmd: ls -l -a -s
      cwd: /
      name: my_ls
      shell: true
      output: log
      emulate_tty: true
      sigkill_timeout: 4.0
      sigterm_timeout: 7.0
      launch-prefix: $(env LAUNCH_PREFIX '')
      env:
        - name: var
          value: "1"
