# The task's scripted mplib solver, planning from the replayed state: the upper bound
# (~100% on an oracle-filtered bank).
name: oracle
display_name: Oracle
family: reference
order: 0
tasks: null               # null: every task
model:
  _target_: roboreel.policies.oracle.OraclePolicy
