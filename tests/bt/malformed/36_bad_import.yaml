imports: [no_such_skill_module_xyz]
root: success
