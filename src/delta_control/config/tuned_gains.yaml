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
  sta:
    lam: 1.6632108358606477
    k1: 91.59528158713735
    k2: 2000.0
cost:
  pd:
    tuned: 0.0007144350004633345
    default: 0.0020368458901200083
  smc:
    tuned: 0.00032748046344478494
    default: 0.0007411004109929073
  fosmc:
    tuned: 0.0004993377305432928
    default: 0.0007939599504132235
  sta:
    tuned: 0.00034430912292513394
    default: 0.0008300067996543485
