"""The sandbox a lab program's process runs in, from the outside: what this machine has
(:mod:`~lab.sandbox.probe`), the bubblewrap command that builds the program's view of the
machine (:mod:`~lab.sandbox.bwrap`), its cgroup v2 limits where the machine delegates one
(:mod:`~lab.sandbox.cgroup`), and the files it leaves in its scratch, taken out as plain
files (:mod:`~lab.sandbox.scratch`). Inside, the process confines itself further
(:mod:`lab.confinement`): its user, its resource limits, the system calls it may make
(:mod:`~lab.sandbox.syscalls`) and, where the kernel has it, Landlock
(:mod:`~lab.sandbox.landlock`)."""
