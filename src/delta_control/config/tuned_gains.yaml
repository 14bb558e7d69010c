note: 'PSO-tuned gains (scripts/tune_gains.py); cost: delta_ident.tuning.tracking_cost'
gains:
  pd:
    kp: 400.0
    kd: 60.0
  smc:
    lam: 1.8715115822248836
    ks: 10.0
    eta: 0.583856106770132
    switching: sat
    boundary: 0.02
  fosmc:
    kp: 100.0
    alpha: 0.010035621507497289
    ks: 0.22104459775118837
    eta: 0.04767553076929787
    switching: sat
    boundary: 0.02
cost:
  pd:
    tuned: 0.0007144350004633469
    default: 0.0020368458901199923
  smc:
    tuned: 0.00032748046344472834
    default: 0.000741100410992911
  fosmc:
    tuned: 0.000499337730543311
    default: 0.000793959950413215
