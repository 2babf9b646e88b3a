Rigid[] rigids
